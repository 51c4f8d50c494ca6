/* Camera rays: one per path slot, jittered within the pixel by the pixel filter. A wave may hold several
 * samples of a small image (core/sample_waves.py): slot i renders sample i / sample_slots of the wave. */
#ifndef CLRT_CAMERA_CL
#define CLRT_CAMERA_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "kernel_interface.h" /* generated: the kernels' parameters (core/kernel_interface.py) */
#include "geometry.cl"
#include "sampler.cl"

#define FILTER_TABLE_SIZE 256

/* An offset in pixels drawn from the pixel filter: the host tabulates the inverse of the filter's CDF. */
HOT_INLINE float filter_offset(__global const float *filter_table, float u)
{
    float x = u * (float)(FILTER_TABLE_SIZE - 1);
    int i = min((int)x, FILTER_TABLE_SIZE - 2);
    float f = x - (float)i;
    return mix(filter_table[i], filter_table[i + 1], f);
}

__kernel void generate_camera_rays(GENERATE_CAMERA_RAYS_PARAMS)
{
    int i = get_global_id(0);
    if (i >= params->slot_count) return;
    int sub = i / params->sample_slots; /* which of the wave's samples this slot renders */
    int pixel = params->pixel_offset + (i - sub * params->sample_slots); /* in the region, row-major from its
                                                                             top-left corner */
    shadow_active[i] = 0; /* no shadow ray yet (work_list.cl clears each flag it lists) */
    if (i >= params->wave_slots || pixel >= params->region_width * params->region_height) {
        active[i] = 0;
        paths[i].flags = 0;
        return;
    }
    uint sample_index = wave_samples[sub];
    int px = params->region_x + pixel % params->region_width;
    int py = params->region_y + pixel / params->region_width;
    uint4 rng = rng_states[i];
    /* Keyed on the frame pixel and the sample's number: the same noise whichever device, tile chunk or slot
     * renders it. */
    sampler_begin_sample(&rng, sample_index, sampler_key(sampler_seed, (uint)(py * params->image_width + px)));
    float sx = (float)px + 0.5f +
               filter_offset(filter_table, rng_uniform(&rng));
    float sy = (float)py + 0.5f +
               filter_offset(filter_table, rng_uniform(&rng));
    /* Film position in [-1, 1] over the full frame: +x right, +y up (row 0 is the top of the image). */
    float x = 2.0f * sx / (float)params->image_width - 1.0f;
    float y = 1.0f - 2.0f * sy / (float)params->image_height;

    Camera cam = *camera;
    float3 forward = cam.forward.xyz;
    float3 on_plane = cam.shift.xyz + x * cam.right.xyz + y * cam.up.xyz;
    float3 origin, dir;
    float tmin, tmax;
    if (as_int(cam.position.w) == CAMERA_ORTHOGRAPHIC) {
        origin = cam.position.xyz + on_plane;
        dir = forward;
        tmin = cam.forward.w;
        tmax = cam.shift.w;
    } else {
        origin = cam.position.xyz;
        dir = normalize(forward + on_plane);
        /* Clipping is planar, as in Blender: distances along the view axis become distances along the ray. */
        float cos_view = dot(dir, forward);
        tmin = cam.forward.w / cos_view;
        tmax = cam.shift.w / cos_view;
        float aperture = cam.right.w;
        if (aperture > 0.0f) {
            /* Thin lens: rays through a uniform point of the aperture disk meet at the focus plane. */
            float3 focus = origin + dir * (cam.up.w / cos_view);
            float r = aperture * sqrt(rng_uniform(&rng));
            float2 cs = r * unit_circle(rng_uniform(&rng));
            origin += cs.x * normalize(cam.right.xyz) + cs.y * normalize(cam.up.xyz);
            dir = normalize(focus - origin);
            float cos_lens = dot(dir, forward);
            tmin = cam.forward.w / cos_lens;
            tmax = cam.shift.w / cos_lens;
        }
    }
    rng_states[i] = rng;
    Ray r;
    r.origin = (float4)(origin, tmin);
    r.direction = (float4)(dir, tmax);
    rays[i] = r;
    active[i] = 1;
    PathState p;
    p.throughput = (float4)(1.0f, 1.0f, 1.0f, 0.0f);
    p.radiance = (float4)(0.0f);
    p.pixel = pixel;
    p.bounce = 0;
    p.flags = PATH_ALIVE;
    p.world_pdf = 0.0f;
    p.lobe_bounces = (int4)(0);
    p.min_ray_pdf = FLT_MAX; /* a camera ray is as sharp as paths get: Filter Glossy leaves its first hit alone */
    p.last_bounce = -1;
    p.pad1 = p.pad2 = 0;
    paths[i] = p;
}

#endif
