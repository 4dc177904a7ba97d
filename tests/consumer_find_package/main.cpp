// Consumer of an installed camo (find_package): returns 0 when the library works.
#include <camo/camo.hpp>

int main() {
    camo::Image<unsigned char> image(4, 4, 3);
    return image.width() == 4 ? 0 : 1;
}
