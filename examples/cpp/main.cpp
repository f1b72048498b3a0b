// SPDX-License-Identifier: Apache-2.0
// example_denoise IN.exr OUT.exr: the library call a compositing host makes.
#include <specden/denoise.h>

#include <cstdio>

int main(int argc, char** argv)
{
    if (argc != 3) {
        std::fprintf(stderr, "usage: example_denoise IN.exr OUT.exr\n");
        return 2;
    }
    OIIO::ImageBuf src(argv[1]);
    specden::Report report;
    OIIO::ImageBuf dst = specden::denoise(src, {}, {}, {}, 0, &report);
    if (dst.has_error()) {
        std::fprintf(stderr, "example_denoise: %s\n", dst.geterror().c_str());
        return 1;
    }
    if (!dst.write(argv[2])) {
        std::fprintf(stderr, "example_denoise: %s\n", dst.geterror().c_str());
        return 1;
    }
    std::printf("%s\nexample_denoise: wrote %s\n", report.summary.c_str(), argv[2]);
    return 0;
}
