// Builds the bundled sample in examples/assets/ from the CC0 photographs of ../shared/data:
//   background.png  Black Canyon (T. H. O'Sullivan, 1871; Getty Open Content, CC0), box-filtered to 512 px wide
//   cat.png         one frame of Muybridge's running cat (1887; Getty Open Content, CC0), RGBA; the alpha
//                   is made here: Otsu threshold of the dark cat on the light paper, an opening that removes
//                   the thin grid lines, the largest connected component, holes filled.
// Build and run (needs libstb-dev):
//   g++ -std=c++17 -O2 -isystem /usr/include/stb tools/make_sample.cpp -o /tmp/make_sample -lstb
//   /tmp/make_sample ../shared/data examples/assets tests/data
#include <stb_image.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

struct Img {
    int w = 0, h = 0, c = 0;
    std::vector<unsigned char> p;
    unsigned char& at(int x, int y, int k) { return p[(size_t(y) * w + x) * c + k]; }
};

static Img load(const std::string& f) {
    Img im;
    unsigned char* d = stbi_load(f.c_str(), &im.w, &im.h, &im.c, 3);
    if (!d) {
        std::fprintf(stderr, "cannot read %s: %s\n", f.c_str(), stbi_failure_reason());
        std::exit(1);
    }
    im.c = 3;
    im.p.assign(d, d + size_t(im.w) * im.h * 3);
    stbi_image_free(d);
    return im;
}

static Img box_resize(Img& s, int nw) {
    Img o;
    o.w = nw;
    o.h = int(double(s.h) * nw / s.w + 0.5);
    o.c = s.c;
    o.p.resize(size_t(o.w) * o.h * o.c);
    const double fx = double(s.w) / o.w, fy = double(s.h) / o.h;
    for (int y = 0; y < o.h; ++y)
        for (int x = 0; x < o.w; ++x)
            for (int k = 0; k < o.c; ++k) {
                double acc = 0, wsum = 0;
                for (int sy = int(y * fy); sy < std::min(s.h, int((y + 1) * fy + 0.999)); ++sy)
                    for (int sx = int(x * fx); sx < std::min(s.w, int((x + 1) * fx + 0.999)); ++sx) {
                        acc += s.at(sx, sy, k);
                        wsum += 1;
                    }
                o.at(x, y, k) = (unsigned char)(acc / wsum + 0.5);
            }
    return o;
}

int main(int argc, char** argv) {
    if (argc != 3 && argc != 4) {
        std::fprintf(stderr, "usage: make_sample DATA_DIR OUT_DIR [TEST_DATA_DIR]\n");
        return 2;
    }
    const std::string data = argv[1], out = argv[2];
    Img bg = load(data + "/bg_black_canyon.jpg");
    Img small = box_resize(bg, 512);
    stbi_write_png((out + "/background.png").c_str(), small.w, small.h, 3, small.p.data(), small.w * 3);

    Img sheet = load(data + "/fg_muybridge_cat_24frames.jpg");
    // the first frame (a walking cat, legs apart); the sheet is a 6 x 4 grid
    const int col = 0, row = 0;
    const int fx0 = sheet.w * col / 6 + 12, fx1 = sheet.w * (col + 1) / 6 - 6;
    const int fy0 = sheet.h * row / 4 + 8, fy1 = sheet.h * (row + 1) / 4 - 8;
    const int w = fx1 - fx0, h = fy1 - fy0;
    std::vector<int> grey(size_t(w) * h);
    int hist[256] = {0};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int g = (sheet.at(fx0 + x, fy0 + y, 0) * 30 + sheet.at(fx0 + x, fy0 + y, 1) * 59 + sheet.at(fx0 + x, fy0 + y, 2) * 11) / 100;
            grey[size_t(y) * w + x] = g;
            hist[g]++;
        }
    // Otsu
    double best = -1;
    int thr = 128;
    const double total = double(w) * h;
    double sum = 0;
    for (int i = 0; i < 256; ++i) sum += i * double(hist[i]);
    double wb = 0, sb = 0;
    for (int t = 0; t < 256; ++t) {
        wb += hist[t];
        sb += t * double(hist[t]);
        if (wb == 0 || wb == total) continue;
        const double mb = sb / wb, mf = (sum - sb) / (total - wb);
        const double between = wb * (total - wb) * (mb - mf) * (mb - mf);
        if (between > best) best = between, thr = t;
    }
    std::vector<unsigned char> m(size_t(w) * h), t2(size_t(w) * h);
    for (size_t i = 0; i < m.size(); ++i) m[i] = grey[i] <= thr;
    auto morph = [&](bool erode, int r) {
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                bool v = erode;
                for (int dy = -r; dy <= r; ++dy)
                    for (int dx = -r; dx <= r; ++dx) {
                        if (dx * dx + dy * dy > r * r) continue;
                        const int xx = x + dx, yy = y + dy;
                        const bool s = xx >= 0 && yy >= 0 && xx < w && yy < h && m[size_t(yy) * w + xx];
                        if (erode) v = v && s; else v = v || s;
                    }
                t2[size_t(y) * w + x] = v;
            }
        m.swap(t2);
    };
    morph(true, 1);   // opening removes the 1-2 px grid lines
    morph(false, 1);
    // largest 4-connected component
    std::vector<int> lab(m.size(), -1), stack;
    int bestlab = -1;
    size_t bestsize = 0;
    int nl = 0;
    for (size_t i = 0; i < m.size(); ++i) {
        if (!m[i] || lab[i] >= 0) continue;
        size_t n = 0;
        stack.push_back(int(i));
        lab[i] = nl;
        while (!stack.empty()) {
            const int q = stack.back();
            stack.pop_back();
            ++n;
            const int qx = q % w, qy = q / w;
            const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
            for (auto& d : nb) {
                const int xx = qx + d[0], yy = qy + d[1];
                if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                const size_t j = size_t(yy) * w + xx;
                if (m[j] && lab[j] < 0) lab[j] = nl, stack.push_back(int(j));
            }
        }
        if (n > bestsize) bestsize = n, bestlab = nl;
        ++nl;
    }
    for (size_t i = 0; i < m.size(); ++i) m[i] = lab[i] == bestlab;
    // fill holes: outside = flood from the border over non-mask pixels
    std::vector<unsigned char> outside(m.size(), 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if ((x == 0 || y == 0 || x == w - 1 || y == h - 1) && !m[size_t(y) * w + x]) {
                stack.push_back(y * w + x);
                outside[size_t(y) * w + x] = 1;
            }
    while (!stack.empty()) {
        const int q = stack.back();
        stack.pop_back();
        const int qx = q % w, qy = q / w;
        const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
        for (auto& d : nb) {
            const int xx = qx + d[0], yy = qy + d[1];
            if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
            const size_t j = size_t(yy) * w + xx;
            if (!m[j] && !outside[j]) outside[j] = 1, stack.push_back(int(j));
        }
    }
    int bx0 = w, by0 = h, bx1 = -1, by1 = -1;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const size_t i = size_t(y) * w + x;
            m[i] = !outside[i];
            if (m[i]) bx0 = std::min(bx0, x), by0 = std::min(by0, y), bx1 = std::max(bx1, x), by1 = std::max(by1, y);
        }
    const int pad = 3;
    bx0 = std::max(0, bx0 - pad), by0 = std::max(0, by0 - pad), bx1 = std::min(w - 1, bx1 + pad), by1 = std::min(h - 1, by1 + pad);
    const int ow = bx1 - bx0 + 1, oh = by1 - by0 + 1;
    std::vector<unsigned char> rgba(size_t(ow) * oh * 4);
    for (int y = 0; y < oh; ++y)
        for (int x = 0; x < ow; ++x) {
            unsigned char* d = &rgba[(size_t(y) * ow + x) * 4];
            for (int k = 0; k < 3; ++k) d[k] = sheet.at(fx0 + bx0 + x, fy0 + by0 + y, k);
            d[3] = m[size_t(by0 + y) * w + bx0 + x] ? 255 : 0;
        }
    stbi_write_png((out + "/cat.png").c_str(), ow, oh, 4, rgba.data(), ow * 4);
    std::printf("background %dx%d, cat %dx%d (Otsu threshold %d, %zu px)\n", small.w, small.h, ow, oh, thr, bestsize);

    // Chelsea's face: a hand-drawn polygon (ears, cheeks, chin) on the 451x300 photo, then the
    // photo and its mask are box-filtered to half size.
    Img face = load(data + "/fg_cat_chelsea.png");
    const double poly[][2] = {{62, 4},   {135, 42},  {222, 28},  {312, 40},  {392, 8},   {404, 112},
                              {386, 192}, {334, 252}, {262, 294}, {192, 292}, {112, 252}, {44, 192}, {22, 92}};
    const int np = int(sizeof poly / sizeof poly[0]);
    Img fm;
    fm.w = face.w, fm.h = face.h, fm.c = 4;
    fm.p.resize(size_t(fm.w) * fm.h * 4);
    for (int y = 0; y < face.h; ++y)
        for (int x = 0; x < face.w; ++x) {
            bool inside = false;  // even-odd rule at the pixel centre
            const double px = x + 0.5, py = y + 0.5;
            for (int i = 0, j = np - 1; i < np; j = i++) {
                const double xi = poly[i][0], yi = poly[i][1], xj = poly[j][0], yj = poly[j][1];
                if ((yi > py) != (yj > py) && px < (xj - xi) * (py - yi) / (yj - yi) + xi) inside = !inside;
            }
            for (int k = 0; k < 3; ++k) fm.at(x, y, k) = face.at(x, y, k);
            fm.at(x, y, 3) = inside ? 255 : 0;
        }
    Img half = box_resize(fm, fm.w / 2);
    for (auto i = size_t(3); i < half.p.size(); i += 4) half.p[i] = half.p[i] >= 128 ? 255 : 0;
    stbi_write_png((out + "/cat_face.png").c_str(), half.w, half.h, 4, half.p.data(), half.w * 4);
    std::printf("cat face %dx%d\n", half.w, half.h);

    // Small copies for the test suite as binary PNM (the tests read them without stb):
    // the background at 256 px wide (PPM) and the face at a quarter (PAM with alpha).
    if (argc == 4) {
        const std::string td = argv[3];
        Img bgs = box_resize(small, 256);
        FILE* f = std::fopen((td + "/sample_bg.ppm").c_str(), "wb");
        std::fprintf(f, "P6\n%d %d\n255\n", bgs.w, bgs.h);
        std::fwrite(bgs.p.data(), 1, bgs.p.size(), f);
        std::fclose(f);
        Img fq = box_resize(half, half.w / 2);
        for (auto i = size_t(3); i < fq.p.size(); i += 4) fq.p[i] = fq.p[i] >= 128 ? 255 : 0;
        f = std::fopen((td + "/sample_face.pam").c_str(), "wb");
        std::fprintf(f, "P7\nWIDTH %d\nHEIGHT %d\nDEPTH 4\nMAXVAL 255\nTUPLTYPE RGB_ALPHA\nENDHDR\n", fq.w, fq.h);
        std::fwrite(fq.p.data(), 1, fq.p.size(), f);
        std::fclose(f);
        std::printf("test data: background %dx%d, face %dx%d\n", bgs.w, bgs.h, fq.w, fq.h);
    }
    return 0;
}
