// SPDX-License-Identifier: Apache-2.0
// A training crop's place and augmentation (flips, transpose, colour permutation), and
// taking a packed image through it: the still and the sequence datasets crop alike.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

namespace specden {

struct CropTransform {
    int x0 = 0, y0 = 0, size = 0;
    bool flip_x = false, flip_y = false, transpose = false;
    int perm[3] = {0, 1, 2};

    /// A crop of `size` at a random place of a `width` x `height` image, randomly flipped,
    /// transposed and permuted: the draws in this order, which a dataset's crops of a given
    /// (seed, step, index) depend on.
    template <class Rng>
    static CropTransform random(Rng& rng, int width, int height, int size)
    {
        auto pick = [&](uint64_t n) { return uint64_t(rng() % n); };
        CropTransform t;
        t.size = size;
        t.x0 = int(pick(uint64_t(width - size + 1)));
        t.y0 = int(pick(uint64_t(height - size + 1)));
        t.flip_x = rng() & 1, t.flip_y = rng() & 1, t.transpose = rng() & 1;
        std::shuffle(t.perm, t.perm + 3, rng);
        return t;
    }

    /// The crop of `src` (packed, `width` pixels a row, `channels` a pixel) into `dst`;
    /// `permute`: channel c from perm[c] (colours); `normal`: camera-space vectors turned
    /// with the geometry. An empty `src` gives an empty `dst`.
    void take(const std::vector<float>& src, int width, int channels, std::vector<float>& dst, bool permute,
              bool normal) const
    {
        if (src.empty()) {
            dst.clear();
            return;
        }
        dst.resize(size_t(size) * size * size_t(channels));
        for (int y = 0; y < size; ++y)
            for (int x = 0; x < size; ++x) {
                int sx = transpose ? y : x, sy = transpose ? x : y;
                if (flip_x) sx = size - 1 - sx;
                if (flip_y) sy = size - 1 - sy;
                const float* p = &src[(size_t(y0 + sy) * width + x0 + sx) * channels];
                float* d = &dst[(size_t(y) * size + x) * channels];
                for (int c = 0; c < channels; ++c) d[c] = p[permute ? perm[c] : c];
                if (normal) {
                    // Camera-space normals follow the geometry. Pixels were fetched
                    // through flip(transpose(x, y)), so vectors map by the inverse:
                    // flips first, then the transpose. Camera y is up while image y is
                    // down, so an image transpose maps (x, y) to (-y, -x).
                    if (flip_x) d[0] = -d[0];
                    if (flip_y) d[1] = -d[1];
                    if (transpose) {
                        const float nx = d[0];
                        d[0] = -d[1];
                        d[1] = -nx;
                    }
                }
            }
    }
};

}  // namespace specden
