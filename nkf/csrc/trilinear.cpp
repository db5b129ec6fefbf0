// Trilinear interpolation of a feature grid at points, for inference (no gradients).
//
// The grid is channels-last: table[(ix * m + iy) * m + iz][c] for an (m, m, m) grid of d
// channels over the cube [-half, half]^3, cell centres at -half + (i + 1/2) * 2 half / m; this is
// torch's grid_sample with align_corners=False and border padding (nkf/backbone.py:interpolate,
// which tests/test_fused.py compares it with).  out: (n, d), rows [i0, i1).

#include <cmath>
#include <cstdint>

#include "clones.h"

namespace {

template <typename T>
static inline __attribute__((always_inline)) void trilinear(const T* table, int64_t m, int64_t d, T half,
                                                            const T* points, int64_t i0, int64_t i1, T* out) {
    const T scale = T(0.5) * T(m) / half, top = T(m - 1);
    for (int64_t i = i0; i < i1; ++i) {
        int64_t corner[3];
        T t[3];
        for (int a = 0; a < 3; ++a) {
            T u = (points[3 * i + a] + half) * scale - T(0.5);  // voxel coordinate
            u = u > T(0) ? (u < top ? u : top) : T(0);            // border padding
            T lo = std::floor(u);
            lo = lo < top - T(1) ? lo : top - T(1);                // the last cell's upper corner is m - 1
            corner[a] = int64_t(lo);
            t[a] = u - lo;
        }
        const T* base = table + ((corner[0] * m + corner[1]) * m + corner[2]) * d;
        T w[8];
        int64_t offset[8];
#pragma GCC unroll 8
        for (int k = 0; k < 8; ++k) {
            const int bx = (k >> 2) & 1, by = (k >> 1) & 1, bz = k & 1;
            w[k] = (bx ? t[0] : T(1) - t[0]) * (by ? t[1] : T(1) - t[1]) * (bz ? t[2] : T(1) - t[2]);
            offset[k] = ((bx * m + by) * m + bz) * d;
        }
        T* row = out + i * d;
#pragma omp simd
        for (int64_t c = 0; c < d; ++c) {
            T sum = 0;
#pragma GCC unroll 8
            for (int k = 0; k < 8; ++k) sum += w[k] * base[offset[k] + c];
            row[c] = sum;
        }
    }
}

}  // namespace

extern "C" {

NSK_CLONES void nsk_trilinear_f32(const float* table, int64_t m, int64_t d, float half, const float* points,
                                  int64_t i0, int64_t i1, float* out) {
    trilinear<float>(table, m, d, half, points, i0, i1, out);
}

}  // extern "C"
