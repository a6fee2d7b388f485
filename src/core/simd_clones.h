// The instruction sets the core's hot loops are compiled for: GCC's
// target_clones, one clone each, picked once at load time by the CPU
// (an ifunc resolver), on x86-64:
//   arch=x86-64-v4  AVX-512 (F, BW, CD, DQ, VL): 32 vector registers
//                   against 16 (the law pass, a dozen arrays live,
//                   spilled to the stack with 16): 1.24x the kernel at
//                   N = 2000, t_c/50, where the CPU has it;
//   avx2            AVX2 (and what valgrind runs: it has no AVX-512);
//   default         baseline x86-64 (SSE2).
// Every clone does the same multiplies and adds in the same order: no FMA
// (-ffp-contract=off on the core, CMakeLists.txt), no reassociation, a
// select wherever the source has one.  So the clones give the same bits
// and a run is the same bits on any x86-64 CPU (the golden hashes, the
// stress window's among them, pass natively on AVX-512 and under valgrind
// on AVX2; a 60 t0 paper-scene run's checkpoint and bag are byte-identical
// between the two; docs/PERFORMANCE.md, "AVX-512 clones").
#pragma once

#if defined(__x86_64__)
#define GD_SIMD_CLONES __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define GD_SIMD_CLONES  // other architectures: one build, for the compiler's target
#endif
