/* The CLRT kernel program. The host inlines these includes (core/device.py) and compiles the result once per
 * device and set of -D defines. */
#include "types.h"
#include "geometry.cl"
#include "rng.cl"
#include "traverse.cl"
#include "camera.cl"
#include "lights.cl"
#include "bsdf.cl"
#include "bsdf_probe.cl"
#include "shade.cl"
#include "film.cl"
