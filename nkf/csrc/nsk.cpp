// The Neural Spline kernel, fused: one square root per entry, no temporaries.
//
// Inputs are homogeneous vectors already divided by their norms (x^ = x~ / a,
// z^ = z~ / b), so an entry needs only c = <x^, z^> = cos(theta):
//
//   K(x, z) = a b / pi * k(c),   k(c) = sin(theta) + 2 (pi - theta) c
//           = a b / pi * (2 pi max(c, 0) + sqrt(1 - |c|) R(|c|))
//   k'(c)   = c / sin(theta) + 2 (pi - theta)
//           = 2 pi [c >= 0] + sign(c) E(|c|) / sqrt(1 - |c|)
//
// with R and E smooth polynomials (coefficients.h, from gen_coefficients.py).
// The callers (nkf/fused.py) scale by a b / pi and split rows between threads;
// every function here works on a row range [i0, i1) and is single-threaded.
//
// 1 - |c| below SNAP (a few units in the last place) is taken as exactly 0:
// rounding in the normalised inner product would otherwise put noise of size
// sqrt(eps) on K(x, x).  The derivative's 1 / sqrt(1 - |c|) is clamped at
// 1 / sin_min, which only touches (numerically) coincident pairs, and dropped
// where the gap snapped to 0.
//
// Built with target_clones, so one binary runs AVX-512, AVX2 or baseline code,
// chosen when the library is loaded.

#include <cmath>
#include <cstdint>

#include "clones.h"

#include "coefficients.h"

namespace {

template <typename T> struct Fit;
template <> struct Fit<float> {
    static constexpr int nr = sizeof(R_float) / sizeof(float), ne = sizeof(E_float) / sizeof(float);
    static const float* r() { return R_float; }
    static const float* e() { return E_float; }
    static constexpr float snap = 8 * 1.1920929e-07f, sin_min = 1e-6f;
};
template <> struct Fit<double> {
    static constexpr int nr = sizeof(R_double) / sizeof(double), ne = sizeof(E_double) / sizeof(double);
    static const double* r() { return R_double; }
    static const double* e() { return E_double; }
    static constexpr double snap = 4 * 2.220446049250313e-16, sin_min = 1e-6;
};

constexpr double kTwoPi = 6.283185307179586476925286766559;

template <typename T, int N>
static inline __attribute__((always_inline)) T horner(const T* coef, T s) {
    T value = coef[N - 1];
    for (int i = N - 2; i >= 0; --i) value = value * s + coef[i];
    return value;
}

// k(c)
template <typename T>
static inline __attribute__((always_inline)) T entry(T c) {
    T t = c < 0 ? -c : c;
    t = t < T(1) ? t : T(1);
    const T gap = T(1) - t;
    const T root = gap > Fit<T>::snap ? std::sqrt(gap) : T(0);
    const T ramp = c > 0 ? c : T(0);
    return T(kTwoPi) * ramp + root * horner<T, Fit<T>::nr>(Fit<T>::r(), T(2) * t - T(1));
}

// k(c) and k'(c)
template <typename T>
static inline __attribute__((always_inline)) void entry_grad(T c, T& k, T& dk) {
    T t = c < 0 ? -c : c;
    t = t < T(1) ? t : T(1);
    const T gap = T(1) - t;
    const T root = gap > Fit<T>::snap ? std::sqrt(gap) : T(0);
    const T s = T(2) * t - T(1);
    const T ramp = c > 0 ? c : T(0);
    k = T(kTwoPi) * ramp + root * horner<T, Fit<T>::nr>(Fit<T>::r(), s);
    // coincident pairs (root snapped to 0) drop the singular term: K(x, x) = 2 |x~|^2 then gets its exact gradient
    const T e = root > 0 ? horner<T, Fit<T>::ne>(Fit<T>::e(), s) / (root > Fit<T>::sin_min ? root : Fit<T>::sin_min)
                         : T(0);
    dk = (c >= 0 ? T(kTwoPi) + e : -e);
}

// 64-byte vectors (16 floats or 8 doubles); GCC splits them where the target has narrower registers.
template <typename T> using Vec __attribute__((vector_size(64))) = T;

// c[r][j] = <x_r, z_j> for kRows rows and one tile of columns, GEMM-style: a register block of
// kRows x kGroup vectors, so each coordinate costs kGroup loads of z and kRows broadcasts of x for
// kRows * kGroup fused multiply-adds.
template <typename T, int kRows, int64_t kTile>
static inline __attribute__((always_inline)) void inner_products(const T* x, int64_t d, const T* zt, int64_t m,
                                                                 int64_t width, T (*c)[kTile]) {
    constexpr int kLanes = 64 / sizeof(T), kGroup = 1;
    int64_t j = 0;
    for (; j + kGroup * kLanes <= width; j += kGroup * kLanes) {
        Vec<T> acc[kRows][kGroup] = {};
        for (int64_t k = 0; k < d; ++k) {
            Vec<T> z[kGroup];
            __builtin_memcpy(z, zt + k * m + j, sizeof(z));
#pragma GCC unroll 16
            for (int r = 0; r < kRows; ++r) {
                const T xr = x[r * d + k];
#pragma GCC unroll 16
                for (int g = 0; g < kGroup; ++g) acc[r][g] += xr * z[g];
            }
        }
        for (int r = 0; r < kRows; ++r) __builtin_memcpy(&c[r][j], acc[r], sizeof(acc[r]));
    }
    for (; j < width; ++j)
        for (int r = 0; r < kRows; ++r) {
            T s = 0;
            for (int64_t k = 0; k < d; ++k) s += x[r * d + k] * zt[k * m + j];
            c[r][j] = s;
        }
}

// out[i] = sum_j w[j] k(<x_i, z_j>) for rows [i0, i1); x: (n, d) rows, zt: (d, m) columns.
// Columns go in tiles that stay in L1, rows kRows at a time (a short last block is padded by
// repeating its last row).
template <typename T, typename A>
static inline __attribute__((always_inline)) void matvec(const T* x, const T* zt, const T* w, int64_t m, int64_t d,
                                                         int64_t i0, int64_t i1, A* out) {
    constexpr int64_t kTile = 256;
    constexpr int kRows = 8;
    alignas(64) T c[kRows][kTile];
    T pad[kRows * 64];
    for (int64_t i = i0; i < i1; ++i) out[i] = A(0);
    for (int64_t j0 = 0; j0 < m; j0 += kTile) {
        const int64_t width = j0 + kTile < m ? kTile : m - j0;
        const T* wt = w + j0;
        for (int64_t i = i0; i < i1; i += kRows) {
            const int64_t rows = i + kRows <= i1 ? kRows : i1 - i;
            const T* xi = x + i * d;
            if (rows < kRows && d <= 64) {
                for (int r = 0; r < kRows; ++r)
                    for (int64_t k = 0; k < d; ++k) pad[r * d + k] = x[(i + (r < rows ? r : rows - 1)) * d + k];
                xi = pad;
            } else if (rows < kRows) {
                for (int64_t r = 0; r < rows; ++r) {  // d > 64: one row at a time
                    A s = 0;
                    for (int64_t j = 0; j < width; ++j) {
                        T cj = 0;
                        for (int64_t k = 0; k < d; ++k) cj += x[(i + r) * d + k] * zt[k * m + j0 + j];
                        s += A(wt[j] * entry(cj));
                    }
                    out[i + r] += s;
                }
                continue;
            }
            inner_products<T, kRows, kTile>(xi, d, zt + j0, m, width, c);
            for (int64_t r = 0; r < rows; ++r) {
                const T* cr = c[r];
                A s = 0;
#pragma omp simd reduction(+ : s)
                for (int64_t j = 0; j < width; ++j) s += A(wt[j] * entry(cr[j]));
                out[i + r] += s;
            }
        }
    }
}

// c[i, j] <- a[i] b[j] / pi * k(c[i, j]) in place, rows [i0, i1) of an (n, m) block.
template <typename T>
static inline __attribute__((always_inline)) void gram(T* c, const T* a, const T* b, int64_t m, int64_t i0,
                                                       int64_t i1) {
    for (int64_t i = i0; i < i1; ++i) {
        T* row = c + i * m;
        const T ai = a[i] * T(1.0 / M_PI);
#pragma omp simd
        for (int64_t j = 0; j < m; ++j) row[j] = ai * b[j] * entry(row[j]);
    }
}

// With g the incoming gradient of the entries: c[i, j] <- g (k - c k'), g[i, j] <- g k', rows [i0, i1).
template <typename T>
static inline __attribute__((always_inline)) void grad(T* c, T* g, int64_t m, int64_t i0, int64_t i1) {
    for (int64_t i = i0; i < i1; ++i) {
        T* crow = c + i * m;
        T* grow = g + i * m;
#pragma omp simd
        for (int64_t j = 0; j < m; ++j) {
            T k, dk;
            const T cj = crow[j];
            entry_grad(cj, k, dk);
            crow[j] = grow[j] * (k - cj * dk);
            grow[j] = grow[j] * dk;
        }
    }
}

// For inner products c: c[i, j] <- k - c k', q[i, j] <- k' (the factors of dK/dx; see nkf/kernels.py).
template <typename T>
static inline __attribute__((always_inline)) void factors(T* c, T* q, int64_t m, int64_t i0, int64_t i1) {
    for (int64_t i = i0; i < i1; ++i) {
        T* crow = c + i * m;
        T* qrow = q + i * m;
#pragma omp simd
        for (int64_t j = 0; j < m; ++j) {
            T k, dk;
            const T cj = crow[j];
            entry_grad(cj, k, dk);
            crow[j] = k - cj * dk;
            qrow[j] = dk;
        }
    }
}

}  // namespace

extern "C" {

NSK_CLONES void nsk_matvec_f32(const float* x, const float* zt, const float* w, int64_t m, int64_t d, int64_t i0,
                               int64_t i1, float* out) {
    matvec<float, float>(x, zt, w, m, d, i0, i1, out);
}
NSK_CLONES void nsk_matvec_f32_f64(const float* x, const float* zt, const float* w, int64_t m, int64_t d, int64_t i0,
                                   int64_t i1, double* out) {
    matvec<float, double>(x, zt, w, m, d, i0, i1, out);
}
NSK_CLONES void nsk_matvec_f64(const double* x, const double* zt, const double* w, int64_t m, int64_t d, int64_t i0,
                               int64_t i1, double* out) {
    matvec<double, double>(x, zt, w, m, d, i0, i1, out);
}
NSK_CLONES void nsk_gram_f32(float* c, const float* a, const float* b, int64_t m, int64_t i0, int64_t i1) {
    gram<float>(c, a, b, m, i0, i1);
}
NSK_CLONES void nsk_gram_f64(double* c, const double* a, const double* b, int64_t m, int64_t i0, int64_t i1) {
    gram<double>(c, a, b, m, i0, i1);
}
NSK_CLONES void nsk_grad_f32(float* c, float* g, int64_t m, int64_t i0, int64_t i1) { grad<float>(c, g, m, i0, i1); }
NSK_CLONES void nsk_grad_f64(double* c, double* g, int64_t m, int64_t i0, int64_t i1) {
    grad<double>(c, g, m, i0, i1);
}
NSK_CLONES void nsk_factors_f32(float* c, float* q, int64_t m, int64_t i0, int64_t i1) {
    factors<float>(c, q, m, i0, i1);
}
NSK_CLONES void nsk_factors_f64(double* c, double* q, int64_t m, int64_t i0, int64_t i1) {
    factors<double>(c, q, m, i0, i1);
}
int nsk_version() { return 2; }

}  // extern "C"
