// SPDX-License-Identifier: Apache-2.0
// Function multi-versioning for hand-written vector loops: one clone per vector
// width, chosen at load time, so that a portable build still runs AVX-512 loops
// where the CPU has them.
#pragma once

#if defined(__clang__)
// Clang 14 (Debian 12) emits target_clones resolvers that other translation units
// cannot link against, so a clang build (the sanitizer and fuzz build) runs the
// baseline loops only.
#define SPECDEN_VECTOR_CLONES
#else
#define SPECDEN_VECTOR_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#endif

// Everything the vector loops call is inlined into each target clone; a call left
// out of line would be compiled for the baseline ISA only.
#define SPECDEN_INLINE __attribute__((always_inline)) inline
