// One binary with AVX-512, AVX2 and baseline code for each exported function, chosen when the
// library is loaded (GCC's target_clones; NSK_NO_CLONES or a non-x86 target builds one version).
#pragma once

#if defined(__x86_64__) && !defined(NSK_NO_CLONES)
#define NSK_CLONES __attribute__((target_clones("arch=skylake-avx512", "arch=haswell", "default")))
#else
#define NSK_CLONES
#endif
