/* MWC64X (David B. Thomas): a multiply-with-carry generator with lag 1.
 * State (x, c) stands for the number x + c * 2^32; one step maps it to A * x + c, whose low word is the new x
 * and high word the new c. The output is x XOR c of the state before the step. The sampler (kernels/sampler.cl)
 * draws from it past its stratified bounces, seeded from the pixel's key and the sample's number. */
#ifndef CLRT_RNG_CL
#define CLRT_RNG_CL
#include "pocl_builtins.cl"

#define MWC64X_A 4294883355u

HOT_INLINE uint mwc64x_next(uint2 *state)
{
    uint x = state->x;
    uint c = state->y;
    uint result = x ^ c;
    uint high = mul_hi(x, MWC64X_A);
    uint low = x * MWC64X_A;
    uint next_x = low + c;
    uint carry = next_x < low ? 1u : 0u; /* the low-word addition overflowed */
    *state = (uint2)(next_x, high + carry);
    return result;
}

/* A uniform float in [0, 1): the top 24 bits, so every value is exact in single precision. */
HOT_INLINE float mwc64x_uniform(uint2 *state)
{
    return (float)(mwc64x_next(state) >> 8) * (1.0f / 16777216.0f);
}

#endif
