/* GENERATED from the kind modules core/lights/<kind>.py (DEVICE_KINDS, DEVICE_SAMPLE, DEVICE_HIT) by
 * `scripts/generate_kernel_interface.py`: edit those, not this file (tests/core/test_kernel_interface.py
 * checks that they agree). kernels/lights.cl includes it once. */
#ifndef CLRT_LIGHT_DISPATCH_H
#define CLRT_LIGHT_DISPATCH_H
#include "types.h"
#include "light_kinds.h"
#include "lights/point.cl"
#include "lights/sun.cl"
#include "lights/area.cl"

/* sample_light's cases: each kind's sample function. */
#define LIGHT_SAMPLE_CASES(light, p, u1, u2, s) \
    case LIGHT_POINT: \
    case LIGHT_SPOT: \
        return sample_point_like(light, p, u1, u2, s); \
    case LIGHT_SUN: \
        return sample_sun(light, p, u1, u2, s); \
    case LIGHT_AREA: \
        return sample_area(light, p, u1, u2, s);

/* hit_light's cases: each kind that bounces can find. */
#define LIGHT_HIT_CASES(light, p, d, tmax, radiance, pdf) \
    case LIGHT_POINT: \
    case LIGHT_SPOT: \
        return hit_point_like(light, p, d, tmax, radiance, pdf); \
    case LIGHT_SUN: \
        return hit_sun(light, p, d, tmax, radiance, pdf); \
    case LIGHT_AREA: \
        return hit_area(light, p, d, tmax, radiance, pdf);

#endif
