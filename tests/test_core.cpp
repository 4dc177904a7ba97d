#include "camo_test.hpp"

#include <set>
#include <type_traits>
#include <utility>

// The internal macros of detail/macro_scope.hpp end with each header's body: none leaks out.
#if defined(CAMO_TRY) || defined(CAMO_TRY_ASSIGN) || defined(CAMO_DETAIL_CHECK) || defined(CAMO_DETAIL_ASSIGN) || \
    defined(CAMO_DETAIL_TRY_ASSIGN) || defined(CAMO_DETAIL_CAT) || defined(CAMO_RESTRICT) || defined(CAMO_DETAIL_NN_VECTOR)
#error "an internal macro of camo leaked out of its headers"
#endif

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_core {

TEST_CASE("rng: deterministic stream and unbiased bounded draws") {
    camo::detail::Rng a(42), b(42), c(43);
    int differ = 0;
    for (int i = 0; i < 100; ++i) {
        const auto x = a.next();
        CHECK(x == b.next());
        differ += x != c.next();  // a neighbouring seed gives another stream
    }
    CHECK(differ == 100);
    camo::detail::Rng r(7);
    int counts[6] = {0, 0, 0, 0, 0, 0};
    for (int i = 0; i < 60000; ++i) counts[r.below(6)]++;
    for (int k = 0; k < 6; ++k) CHECK(std::abs(counts[k] - 10000) < 500);
    for (int i = 0; i < 1000; ++i) {
        const double u = r.uniform();
        CHECK(u >= 0.0);
        CHECK(u < 1.0);
        const auto v = r.between(-3, 3);
        CHECK(v >= -3);
        CHECK(v <= 3);
    }
}

namespace {

camo::Expected<bool> flag(bool v) { return v; }
camo::Expected<bool> refused_flag() {
    return camo::detail::raise(
        camo::Expected<bool>(camo::Status(camo::Errc::invalid_argument, "flag = 2 is not allowed: 0 or 1")));
}

// A range that knows whether it is alive: its iterators check their owner on every read (the
// oracle for a range-for over a destroyed temporary, without a sanitizer).
struct Tracked {
    static std::set<const Tracked*>& live() {
        static std::set<const Tracked*> s;
        return s;
    }
    std::vector<int> v;
    Tracked() { live().insert(this); }
    explicit Tracked(std::vector<int> values) : v(std::move(values)) { live().insert(this); }
    Tracked(const Tracked& o) : v(o.v) { live().insert(this); }
    Tracked(Tracked&& o) noexcept : v(std::move(o.v)) { live().insert(this); }
    Tracked& operator=(const Tracked& o) = default;
    Tracked& operator=(Tracked&& o) noexcept = default;
    ~Tracked() { live().erase(this); }
    struct Iter {
        const Tracked* owner;
        std::size_t i;
        int operator*() const { return live().count(owner) ? owner->v[i] : -1; }
        Iter& operator++() {
            ++i;
            return *this;
        }
        bool operator!=(const Iter& o) const { return i != o.i; }
    };
    Iter begin() const { return Iter{this, 0}; }
    Iter end() const { return Iter{this, v.size()}; }
};
camo::Expected<Tracked> tracked() { return Tracked({3, 1, 4, 1, 5}); }

}  // namespace

TEST_CASE("expected: Expected<bool> compiles; its value is value() or *, bool() is ok()") {
    static_assert(!std::is_convertible<camo::Expected<bool>, bool>::value,
                  "Expected<bool> has no implicit conversion (it would read as ok())");
    static_assert(std::is_convertible<camo::Expected<int>, int>::value, "other Expected<T> still convert to T");
    const camo::Expected<bool> t = flag(true), f = flag(false);
    CHECK(t.ok());
    CHECK(f.ok());
    CHECK(static_cast<bool>(f));  // ok(), not the value
    CHECK(t.value());
    CHECK_FALSE(f.value());
    CHECK(*t);
    CHECK_FALSE(*f);
    CHECK(flag(true).value());
    CHECK_FALSE(*flag(false));
    const int converted = camo::Expected<int>(7);
    CHECK(converted == 7);
    const camo::Expected<bool> e = camo_test::expected_of([] { return refused_flag(); });
    CHECK_FALSE(e.ok());
    CHECK_FALSE(static_cast<bool>(e));
    CHECK(e.status().code() == camo::Errc::invalid_argument);
    CHECK(e.status().message() == "flag = 2 is not allowed: 0 or 1");
}

TEST_CASE("expected: value() and * of a temporary return the value itself (range-for over f().value() is safe)") {
    static_assert(std::is_same<decltype(std::declval<camo::Expected<Tracked>>().value()), Tracked>::value,
                  "value() && returns T, not a reference into the temporary");
    static_assert(std::is_same<decltype(*std::declval<camo::Expected<Tracked>>()), Tracked>::value,
                  "* of an rvalue returns T");
    static_assert(std::is_same<decltype(std::declval<camo::Expected<Tracked>&>().value()), Tracked&>::value,
                  "value() & still returns a reference");
    const std::size_t before = Tracked::live().size();
    std::vector<int> seen;
    for (const int x : tracked().value()) seen.push_back(x);
    CHECK(seen == std::vector<int>{3, 1, 4, 1, 5});
    seen.clear();
    for (const int x : *tracked()) seen.push_back(x);
    CHECK(seen == std::vector<int>{3, 1, 4, 1, 5});
    {
        const auto& kept = tracked().value();  // lifetime extended: a value, not a dangling reference
        CHECK(Tracked::live().count(&kept) == 1);
        CHECK(kept.v == std::vector<int>{3, 1, 4, 1, 5});
    }
    CHECK(Tracked::live().size() == before);
    // moving out leaves an independent value: the Expected keeps a moved-from one
    camo::Expected<Tracked> e = tracked();
    Tracked out = std::move(e).value();
    CHECK(out.v == std::vector<int>{3, 1, 4, 1, 5});
    CHECK(&out != &e.value());
    CHECK(e.value().v.empty());
    out.v.push_back(9);
    CHECK(e.value().v.empty());
    const Tracked converted = tracked();
    CHECK(converted.v.size() == 5);
}

}  // namespace unit_core
