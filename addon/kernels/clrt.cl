/* The CLRT kernel program: the files that hold its kernels. Each file includes what it uses, behind include
 * guards (pocl_builtins.cl first: on PoCL it redefines inline and some builtins); the host inlines the includes,
 * each file once where it is first included (core/device.py kernel_source), and compiles the result once per
 * device and set of -D defines. */
#include "camera.cl"     /* generate_camera_rays */
#include "work_list.cl"  /* gather_work_lists */
#include "traverse.cl"   /* intersect_closest, intersect_any */
#include "shade.cl"      /* shade */
#include "film.cl"       /* trace_shadow_rays, accumulate_samples */
