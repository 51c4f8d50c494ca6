/* What sampling a light gives a shading point (every kind's sample function fills it; kernels/lights.cl). */
#ifndef CLRT_LIGHTS_LIGHT_SAMPLE_CL
#define CLRT_LIGHTS_LIGHT_SAMPLE_CL
#include "pocl_builtins.cl"
#include "types.h"

typedef struct {
    float3 wi;       /* unit direction from the shading point towards the light */
    float distance;  /* to the sampled point (CLRT_FAR for the sun) */
    float3 weight;   /* incident radiance times geometry term over the sampling pdf, without the surface cosine */
    float pdf;       /* solid-angle density of drawing wi (as hit_light() reports it for a bounce, for MIS);
                        0 for a delta light (no size), which bounces never find */
} LightSample;

#endif
