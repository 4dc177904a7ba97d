// camo - a minimal JSON writer for reports (no I/O: builds a std::string).
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_JSON_HPP
#define CAMO_DETAIL_JSON_HPP

#include "../config.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN
namespace detail {

/// Streaming JSON writer with two-space indentation. Numbers are written with up to 10
/// significant digits; NaN and infinities become null (JSON has no such numbers).
class JsonWriter {
public:
    JsonWriter& begin_object() { return open('{'); }
    JsonWriter& end_object() { return close('}'); }
    JsonWriter& begin_array() { return open('['); }
    JsonWriter& end_array() { return close(']'); }
    JsonWriter& key(const std::string& k) {
        comma();
        newline();
        string_literal(k);
        out_ += ": ";
        after_key_ = true;
        return *this;
    }
    JsonWriter& value(double v) {
        item();
        if (!std::isfinite(v)) {
            out_ += "null";
        } else {
            char buf[40];
            if (v == std::floor(v) && std::fabs(v) < 1e15)
                std::snprintf(buf, sizeof buf, "%.0f", v);
            else
                std::snprintf(buf, sizeof buf, "%.10g", v);
            out_ += buf;
        }
        return *this;
    }
    JsonWriter& value(int v) { return value(static_cast<double>(v)); }
    JsonWriter& value(long long v) { return value(static_cast<double>(v)); }
    JsonWriter& value(std::size_t v) { return value(static_cast<double>(v)); }
    /// An unsigned 64-bit integer, written exactly (value(double) rounds above 2^53): seeds.
    JsonWriter& integer(std::uint64_t v) {
        item();
        out_ += std::to_string(v);
        return *this;
    }
    JsonWriter& value(bool v) {
        item();
        out_ += v ? "true" : "false";
        return *this;
    }
    JsonWriter& value(const std::string& v) {
        item();
        string_literal(v);
        return *this;
    }
    JsonWriter& value(const char* v) { return value(std::string(v)); }
    template <class T>
    JsonWriter& kv(const std::string& k, const T& v) {
        key(k);
        return value(v);
    }
    /// An array of numbers on one line.
    template <class T>
    JsonWriter& numbers(const std::vector<T>& v) {
        item();
        out_ += '[';
        for (std::size_t i = 0; i < v.size(); ++i) {
            if (i) out_ += ", ";
            JsonWriter w;
            w.value(static_cast<double>(v[i]));
            out_ += w.str();
        }
        out_ += ']';
        return *this;
    }
    const std::string& str() const { return out_; }

private:
    JsonWriter& open(char c) {
        item();
        out_ += c;
        first_.push_back(true);
        return *this;
    }
    JsonWriter& close(char c) {
        const bool empty = first_.empty() || first_.back();
        if (!first_.empty()) first_.pop_back();
        if (!empty) newline();
        out_ += c;
        return *this;
    }
    void comma() {
        if (!first_.empty()) {
            if (!first_.back()) out_ += ',';
            first_.back() = false;
        }
    }
    void item() {
        if (after_key_) {
            after_key_ = false;
            return;
        }
        if (!first_.empty()) {
            comma();
            newline();
        }
    }
    void newline() {
        out_ += '\n';
        out_.append(2 * first_.size(), ' ');
    }
    void string_literal(const std::string& s) {
        out_ += '"';
        for (char ch : s) {
            const unsigned char c = static_cast<unsigned char>(ch);
            if (c == '"' || c == '\\') {
                out_ += '\\';
                out_ += ch;
            } else if (c < 0x20) {
                char buf[8];
                std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
                out_ += buf;
            } else {
                out_ += ch;
            }
        }
        out_ += '"';
    }
    std::string out_;
    std::vector<bool> first_;
    bool after_key_ = false;
};

}  // namespace detail
CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_JSON_HPP
