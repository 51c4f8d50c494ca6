/* GENERATED from the kind modules core/lights/<kind>.py (DEVICE_KINDS) by
 * `scripts/generate_kernel_interface.py`: edit those, not this file (tests/core/test_kernel_interface.py
 * checks that they agree). Light.position.w & LIGHT_TYPE_MASK (types.h) is one of these. */
#ifndef CLRT_LIGHT_KINDS_H
#define CLRT_LIGHT_KINDS_H

#define LIGHT_POINT 0 /* core/lights/point.py */
#define LIGHT_SUN 1 /* core/lights/sun.py */
#define LIGHT_SPOT 2 /* core/lights/point.py */
#define LIGHT_AREA 3 /* core/lights/area.py */

#endif
