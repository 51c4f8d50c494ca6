/* Camera rays: one per path slot, jittered within the pixel by the pixel filter. A wave may hold several
 * samples of a small image (core/sample_waves.py): slot i renders sample i / sample_slots of the wave. */
#ifndef CLRT_CAMERA_CL
#define CLRT_CAMERA_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "kernel_interface.h" /* generated: the kernels' parameters (core/kernel_interface.py) */
#include "geometry.cl"
#include "sampler.cl"
#include "motion.cl"

#define FILTER_TABLE_SIZE 256

/* An offset in pixels drawn from the pixel filter: the host tabulates the inverse of the filter's CDF. */
HOT_INLINE float filter_offset(__global const float *filter_table, float u)
{
    float x = u * (float)(FILTER_TABLE_SIZE - 1);
    int i = min((int)x, FILTER_TABLE_SIZE - 2);
    float f = x - (float)i;
    return mix(filter_table[i], filter_table[i + 1], f);
}

/* A panoramic camera's ray direction for the film position (x, y) in [-1, 1]^2, as Cycles projects it
 * (kernel/camera/projection.h, with the frames its Blender sync gives the camera):
 * - (u, v) = shift.xy + (x, y) / 2 is Cycles' raster position on its [0, 1]^2 viewplane: u to the right, v up.
 * - Equirectangular: longitude phi = panorama.x u + panorama.y, polar angle theta = panorama.z v + panorama.w
 *   about the camera's up, phi = 0 the view axis and phi > 0 to its left.
 * - Fisheyes: the film offset (a, b) from the centre, r = |(a, b)|, looks theta off the view axis towards the
 *   same side of the image: equidistant (a, b) = 2 (u, v) - 1, theta = r fov / 2, no ray where r > 1;
 *   equisolid (a, b) = ((u, v) - 1/2) x the fitted sensor, theta = 2 asin(r / (2 lens)), no ray beyond the
 *   circle of radius 2 lens sin(fov / 4).
 * - Mirror ball: a viewer on the camera's forward axis sees a unit ball; the image is the ball, (2u - 1, 2v - 1)
 *   its point along the camera's right and up, and the ray is the view reflected there (the centre looks forward,
 *   the rim back); no ray off the ball.
 * Returns false where no ray leaves the camera: Cycles traces nothing there (the sample adds no light). */
inline bool panorama_direction(const Camera *cam, int kind, float x, float y, float3 *dir)
{
    float u = cam->shift.x + 0.5f * x, v = cam->shift.y + 0.5f * y;
    float4 p = cam->panorama;
    float3 right = cam->right.xyz, up = cam->up.xyz, forward = cam->forward.xyz;
    if (kind == CAMERA_EQUIRECTANGULAR) {
        float phi = p.x * u + p.y, theta = p.z * v + p.w;
        float s = sin(theta);
        *dir = s * cos(phi) * forward - s * sin(phi) * right + cos(theta) * up;
        return true;
    }
    if (kind == CAMERA_MIRRORBALL) {
        float a = 2.0f * u - 1.0f, b = 2.0f * v - 1.0f;
        float r2 = a * a + b * b;
        if (r2 > 1.0f) return false;
        float c = sqrt(fmax(1.0f - r2, 0.0f)); /* the ball's normal (a, b, c) on (right, up, forward) */
        /* the direction to the viewer, (0, 0, 1) in those axes, reflected about it: 2 c n - (0, 0, 1) */
        *dir = (2.0f * c) * (a * right + b * up) + (2.0f * c * c - 1.0f) * forward;
        return true;
    }
    bool equidistant = kind == CAMERA_FISHEYE_EQUIDISTANT; /* else CAMERA_FISHEYE_EQUISOLID */
    float a = equidistant ? 2.0f * u - 1.0f : (u - 0.5f) * p.z;
    float b = equidistant ? 2.0f * v - 1.0f : (v - 0.5f) * p.w;
    float r = sqrt(a * a + b * b);
    if (r > (equidistant ? 1.0f : p.y)) return false;
    float theta = equidistant ? r * p.x : 2.0f * asin(r / p.x);
    float s = r > 0.0f ? sin(theta) / r : 0.0f;
    *dir = cos(theta) * forward + s * (a * right + b * up);
    return true;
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
    if (params->adaptive_threshold > 0.0f && adaptive_aux[pixel].w != 0.0f) {
        /* adaptive sampling: the pixel has converged (core/adaptive.py), its slots take no sample and the work
         * lists skip them; accumulate_samples adds nothing for it */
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
    uint key = sampler_key(sampler_seed, (uint)(py * params->image_width + px));
    sampler_begin_sample(&rng, sample_index, key);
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
    int kind = as_int(cam.position.w);
    bool has_ray = true;
    if (CAMERA_IS_PANORAMA(kind)) {
        /* Clipping is spherical, as Cycles clips panoramic rays: distances along the ray. */
        origin = cam.position.xyz;
        has_ray = panorama_direction(&cam, kind, x, y, &dir);
        dir = has_ray ? normalize(dir) : forward;
        tmin = cam.forward.w;
        tmax = cam.shift.w;
    } else if (kind == CAMERA_ORTHOGRAPHIC) {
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
#if CLRT_FEATURE_MOTION
    float time = 0.5f;
    if (cam.motion_info.y != 0.0f) { /* motion blur: the ray's time in the shutter (sampler.cl) */
        time = sampler_time(key, sample_index);
        /* the shutter curve: its inverse CDF, after the filter's table (core/motion.py shutter_table) */
        if (cam.motion_info.z != 0.0f) time = filter_offset(filter_table + FILTER_TABLE_SIZE, time);
        if (cam.motion_info.x != 0.0f) { /* the camera moves: by its motion at that time from the frame's place */
            float4 mx, my, mz;
            motion_transform(camera->motion, time, &mx, &my, &mz);
            float4 fx = cam.from_frame[0], fy = cam.from_frame[1], fz = cam.from_frame[2];
            float3 lo = (float3)(dot(fx.xyz, origin) + fx.w, dot(fy.xyz, origin) + fy.w, dot(fz.xyz, origin) + fz.w);
            float3 ld = (float3)(dot(fx.xyz, dir), dot(fy.xyz, dir), dot(fz.xyz, dir));
            origin = (float3)(dot(mx.xyz, lo) + mx.w, dot(my.xyz, lo) + my.w, dot(mz.xyz, lo) + mz.w);
            dir = normalize((float3)(dot(mx.xyz, ld), dot(my.xyz, ld), dot(mz.xyz, ld)));
        }
    }
    ray_time[i] = time;
#endif
    rng_states[i] = rng;
    Ray r;
    r.origin = (float4)(origin, tmin);
    r.direction = (float4)(dir, tmax);
    rays[i] = r;
    active[i] = has_ray; /* no ray (outside a fisheye's circle): the slot's sample adds nothing but its alpha */
    PathState p;
    p.throughput = (float4)(1.0f, 1.0f, 1.0f, 0.0f);
    p.radiance = (float4)(0.0f);
    p.pixel = pixel;
    p.bounce = 0;
    p.flags = has_ray ? PATH_ALIVE : 0;
    p.world_pdf = 0.0f;
    p.lobe_bounces = (int4)(0);
    p.min_ray_pdf = FLT_MAX; /* a camera ray is as sharp as paths get: Filter Glossy leaves its first hit alone */
    p.last_bounce = -1;
    p.medium = p.volume_bounces = 0; /* the world's medium */
    paths[i] = p;
}

#endif
