// Sum of absolute differences of two runs of 8-bit cells: the inner loop of
// template matching. Two kernels with one contract, so tests and benchmarks can
// hold one against the other:
//
//   sad_scalar  the plain loop (the reference);
//   sad_vector  NEON on ARM (aarch64 and 32-bit armhf with -mfpu=neon*), SSE2
//               on x86-64 (always present there); elsewhere the plain loop.
//
// The sum is an integer, so both kernels return exactly the same value for
// every input. They are inline so the matcher's per-row loop keeps them in
// registers; runs are any length (templates are a few tens of cells wide) and
// any alignment.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>

#if defined(__ARM_NEON) || defined(__ARM_NEON__)
#include <arm_neon.h>
#define RATSLAM_SAD_NEON 1
#elif defined(__SSE2__)
#include <emmintrin.h>
#define RATSLAM_SAD_SSE2 1
#endif

namespace ratslam {

enum class SadKernel { scalar, vector };

// The matcher's loop as it was before the vector kernel (the compiler may
// still vectorise it on its own; benchmarks compare against it as built).
inline std::uint32_t sad_scalar(const std::uint8_t* a, const std::uint8_t* b, std::size_t n) {
    std::uint32_t sum = 0;
    for (std::size_t i = 0; i < n; ++i) sum += static_cast<std::uint32_t>(std::abs(a[i] - b[i]));
    return sum;
}

// Which instructions sad_vector uses on this build ("neon", "sse2" or "scalar").
constexpr const char* sad_vector_isa() {
#if defined(RATSLAM_SAD_NEON)
    return "neon";
#elif defined(RATSLAM_SAD_SSE2)
    return "sse2";
#else
    return "scalar";
#endif
}

// Runs of 16 cells or more end with one more 16-cell load that overlaps the
// last full block; the lanes counted already are masked to zero difference
// (both operands and-ed with the same mask), so no scalar loop runs for
// them. kSadTailMask + r holds 16 - r zeros then r ones: it keeps the last
// r lanes.
alignas(16) inline constexpr std::uint8_t kSadTailMask[32] = {
    0,    0,    0,    0,    0,    0,    0,    0,    0,    0,    0,    0,    0,    0,    0,    0,
    0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};

#if defined(RATSLAM_SAD_NEON)

inline std::uint32_t sad_vector(const std::uint8_t* a, const std::uint8_t* b, std::size_t n) {
    if (n < 16) return sad_scalar(a, b, n);
    // |a - b| per byte, added pairwise into eight 16-bit lanes. Each 16-byte
    // step adds at most 2 * 255 to a lane, so a lane holds 128 steps (2048
    // cells) before it could overflow: flush to 32 bits every 128 steps.
    constexpr std::size_t kStepsPerFlush = 128;
    uint32x4_t total = vdupq_n_u32(0);
    std::size_t i = 0;
    while (n - i >= 16) {
        uint16x8_t lanes = vdupq_n_u16(0);
        for (std::size_t step = 0; step < kStepsPerFlush && n - i >= 16; ++step, i += 16)
            lanes = vpadalq_u8(lanes, vabdq_u8(vld1q_u8(a + i), vld1q_u8(b + i)));
        total = vpadalq_u16(total, lanes);
    }
    if (i < n) {
        const std::size_t r = n - i;  // 1..15 cells left: the last 16, masked
        const uint8x16_t keep = vld1q_u8(kSadTailMask + r);
        const uint8x16_t diff = vandq_u8(vabdq_u8(vld1q_u8(a + n - 16), vld1q_u8(b + n - 16)), keep);
        total = vpadalq_u16(total, vpaddlq_u8(diff));
    }
    // Horizontal sum (vaddvq is aarch64-only; the pairwise form works on both).
    const uint64x2_t pairs = vpaddlq_u32(total);
    return static_cast<std::uint32_t>(vgetq_lane_u64(pairs, 0) + vgetq_lane_u64(pairs, 1));
}

#elif defined(RATSLAM_SAD_SSE2)

inline std::uint32_t sad_vector(const std::uint8_t* a, const std::uint8_t* b, std::size_t n) {
    if (n < 16) return sad_scalar(a, b, n);
    // psadbw sums 8 absolute differences into each 64-bit half: no overflow
    // for any length a template can have.
    __m128i total = _mm_setzero_si128();
    std::size_t i = 0;
    for (; n - i >= 16; i += 16) {
        const __m128i va = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i));
        const __m128i vb = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i));
        total = _mm_add_epi64(total, _mm_sad_epu8(va, vb));
    }
    if (i < n) {
        const std::size_t r = n - i;  // 1..15 cells left: the last 16, masked
        const __m128i keep = _mm_loadu_si128(reinterpret_cast<const __m128i*>(kSadTailMask + r));
        const __m128i va = _mm_and_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(a + n - 16)), keep);
        const __m128i vb = _mm_and_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(b + n - 16)), keep);
        total = _mm_add_epi64(total, _mm_sad_epu8(va, vb));
    }
    const std::uint32_t low = static_cast<std::uint32_t>(_mm_cvtsi128_si32(total));
    const std::uint32_t high = static_cast<std::uint32_t>(_mm_cvtsi128_si32(_mm_unpackhi_epi64(total, total)));
    return low + high;
}

#else

inline std::uint32_t sad_vector(const std::uint8_t* a, const std::uint8_t* b, std::size_t n) {
    return sad_scalar(a, b, n);
}

#endif

}  // namespace ratslam
