/* Spectral nodes of the shader programs: Blackbody and Wavelength (kernels/types.h SVM_BLACKBODY, SVM_WAVELENGTH),
 * with Cycles' definitions in CLRT's working space, Linear Rec.709 (Blender's default scene_linear, the only one
 * the export supports; for it Cycles' rec709_to_rgb is the identity and its xyz_to_rgb the standard D65 XYZ ->
 * Rec.709 matrix, as the Cycles renders in tests/blender/test_shader_nodes.py confirm).
 *
 * The table: the CIE 1931 2-degree colour matching functions xbar, ybar, zbar at 5 nm from 380 to 780 nm (CIE 015;
 * values as the colour-science package publishes them). Cycles tabulates the same functions rounded to four
 * decimals, so the Wavelength node rounds them the same way. */
#ifndef CLRT_SVM_SPECTRAL_CL
#define CLRT_SVM_SPECTRAL_CL
#include "pocl_builtins.cl"

#define SVM_CIE_FIRST_NM 380.0f
#define SVM_CIE_STEP_NM 5.0f
#define SVM_CIE_COUNT 81

__constant float svm_cie_1931[SVM_CIE_COUNT * 3] = {
    0.001368f, 3.9e-05f, 0.006450001f,  /* 380 */
    0.002236f, 6.4e-05f, 0.01054999f,  /* 385 */
    0.004243f, 0.00012f, 0.02005001f,  /* 390 */
    0.00765f, 0.000217f, 0.03621f,  /* 395 */
    0.01431f, 0.000396f, 0.06785001f,  /* 400 */
    0.02319f, 0.00064f, 0.1102f,  /* 405 */
    0.04351f, 0.00121f, 0.2074f,  /* 410 */
    0.07763f, 0.00218f, 0.3713f,  /* 415 */
    0.13438f, 0.004f, 0.6456f,  /* 420 */
    0.21477f, 0.0073f, 1.03905f,  /* 425 */
    0.2839f, 0.0116f, 1.3856f,  /* 430 */
    0.3285f, 0.01684f, 1.62296f,  /* 435 */
    0.34828f, 0.023f, 1.74706f,  /* 440 */
    0.34806f, 0.0298f, 1.7826f,  /* 445 */
    0.3362f, 0.038f, 1.77211f,  /* 450 */
    0.3187f, 0.048f, 1.7441f,  /* 455 */
    0.2908f, 0.06f, 1.6692f,  /* 460 */
    0.2511f, 0.0739f, 1.5281f,  /* 465 */
    0.19536f, 0.09098f, 1.28764f,  /* 470 */
    0.1421f, 0.1126f, 1.0419f,  /* 475 */
    0.09564f, 0.13902f, 0.8129501f,  /* 480 */
    0.05795001f, 0.1693f, 0.6162f,  /* 485 */
    0.03201f, 0.20802f, 0.46518f,  /* 490 */
    0.0147f, 0.2586f, 0.3533f,  /* 495 */
    0.0049f, 0.323f, 0.272f,  /* 500 */
    0.0024f, 0.4073f, 0.2123f,  /* 505 */
    0.0093f, 0.503f, 0.1582f,  /* 510 */
    0.0291f, 0.6082f, 0.1117f,  /* 515 */
    0.06327f, 0.71f, 0.07824999f,  /* 520 */
    0.1096f, 0.7932f, 0.05725001f,  /* 525 */
    0.1655f, 0.862f, 0.04216f,  /* 530 */
    0.2257499f, 0.9148501f, 0.02984f,  /* 535 */
    0.2904f, 0.954f, 0.0203f,  /* 540 */
    0.3597f, 0.9803f, 0.0134f,  /* 545 */
    0.4334499f, 0.9949501f, 0.008749999f,  /* 550 */
    0.5120501f, 1.0f, 0.005749999f,  /* 555 */
    0.5945f, 0.995f, 0.0039f,  /* 560 */
    0.6784f, 0.9786f, 0.002749999f,  /* 565 */
    0.7621f, 0.952f, 0.0021f,  /* 570 */
    0.8425f, 0.9154f, 0.0018f,  /* 575 */
    0.9163f, 0.87f, 0.001650001f,  /* 580 */
    0.9786f, 0.8163f, 0.0014f,  /* 585 */
    1.0263f, 0.757f, 0.0011f,  /* 590 */
    1.0567f, 0.6949f, 0.001f,  /* 595 */
    1.0622f, 0.631f, 0.0008f,  /* 600 */
    1.0456f, 0.5668f, 0.0006f,  /* 605 */
    1.0026f, 0.503f, 0.00034f,  /* 610 */
    0.9384f, 0.4412f, 0.00024f,  /* 615 */
    0.8544499f, 0.381f, 0.00019f,  /* 620 */
    0.7514f, 0.321f, 0.0001f,  /* 625 */
    0.6424f, 0.265f, 4.999999e-05f,  /* 630 */
    0.5419f, 0.217f, 3e-05f,  /* 635 */
    0.4479f, 0.175f, 2e-05f,  /* 640 */
    0.3608f, 0.1382f, 1e-05f,  /* 645 */
    0.2835f, 0.107f, 0.0f,  /* 650 */
    0.2187f, 0.0816f, 0.0f,  /* 655 */
    0.1649f, 0.061f, 0.0f,  /* 660 */
    0.1212f, 0.04458f, 0.0f,  /* 665 */
    0.0874f, 0.032f, 0.0f,  /* 670 */
    0.0636f, 0.0232f, 0.0f,  /* 675 */
    0.04677f, 0.017f, 0.0f,  /* 680 */
    0.0329f, 0.01192f, 0.0f,  /* 685 */
    0.0227f, 0.00821f, 0.0f,  /* 690 */
    0.01584f, 0.005723f, 0.0f,  /* 695 */
    0.01135916f, 0.004102f, 0.0f,  /* 700 */
    0.008110916f, 0.002929f, 0.0f,  /* 705 */
    0.005790346f, 0.002091f, 0.0f,  /* 710 */
    0.004109457f, 0.001484f, 0.0f,  /* 715 */
    0.002899327f, 0.001047f, 0.0f,  /* 720 */
    0.00204919f, 0.00074f, 0.0f,  /* 725 */
    0.001439971f, 0.00052f, 0.0f,  /* 730 */
    0.0009999493f, 0.0003611f, 0.0f,  /* 735 */
    0.0006900786f, 0.0002492f, 0.0f,  /* 740 */
    0.0004760213f, 0.0001719f, 0.0f,  /* 745 */
    0.0003323011f, 0.00012f, 0.0f,  /* 750 */
    0.0002348261f, 8.48e-05f, 0.0f,  /* 755 */
    0.0001661505f, 6e-05f, 0.0f,  /* 760 */
    0.000117413f, 4.24e-05f, 0.0f,  /* 765 */
    8.307527e-05f, 3e-05f, 0.0f,  /* 770 */
    5.870652e-05f, 2.12e-05f, 0.0f,  /* 775 */
    4.150994e-05f, 1.499e-05f, 0.0f   /* 780 */
};

inline float3 svm_cie_entry(int i)
{
    return (float3)(svm_cie_1931[3 * i], svm_cie_1931[3 * i + 1], svm_cie_1931[3 * i + 2]);
}

/* CIE XYZ (D65 white) -> linear Rec.709. */
inline float3 svm_xyz_to_rec709(float3 c)
{
    return (float3)(3.2404542f * c.x - 1.5371385f * c.y - 0.4985314f * c.z,
                    -0.9692660f * c.x + 1.8760108f * c.y + 0.0415560f * c.z,
                    0.0556434f * c.x - 0.2040259f * c.y + 1.0572252f * c.z);
}

/* Wavelength (nm) -> colour, as Cycles defines it: the table linearly interpolated (its index truncated toward
 * zero, so a wavelength just under 380 nm extrapolates the first interval; outside [0, 80) black), to Rec.709,
 * scaled by 1 / 2.52 (Cycles' constant, so that every component stays within 1) and clamped at zero. */
inline float3 svm_wavelength(float nm)
{
    /* The range is tested on nm itself: under PoCL's -cl-unsafe-math-optimizations the compiler may evaluate x
     * as nm * 0.2 - 76, which puts 375 nm a rounding above x = -1; the clamp keeps such roundings in the table. */
    const float last_nm = SVM_CIE_FIRST_NM + SVM_CIE_STEP_NM * (float)(SVM_CIE_COUNT - 1);
    if (!(nm > SVM_CIE_FIRST_NM - SVM_CIE_STEP_NM && nm < last_nm)) return (float3)(0.0f);  /* and NaN */
    float x = (nm - SVM_CIE_FIRST_NM) * (1.0f / SVM_CIE_STEP_NM);
    int i = clamp((int)x, 0, SVM_CIE_COUNT - 2); /* toward zero, as Cycles: 375-380 nm extrapolates entry 0 */
    float t = x - (float)i;
    float3 a = rint(svm_cie_entry(i) * 1e4f) * 1e-4f;
    float3 b = rint(svm_cie_entry(i + 1) * 1e4f) * 1e-4f;
    float3 rgb = svm_xyz_to_rec709(a + t * (b - a)) * (1.0f / 2.52f);
    return fmax(rgb, (float3)(0.0f));
}

/* Blackbody (kelvin) -> colour, as Cycles defines it: Planck's spectral radiance at the temperature, clamped to
 * [800, 12000] K, weighted by the colour matching functions, in Rec.709 and normalised to luminance 1, clamped at
 * zero. Cycles evaluates a piecewise rational fit of this; CLRT sums the 5 nm table, which agrees with that fit
 * within about 1e-3 per component (0.2% at 800 K), as tests/core/test_svm_spectral.py measures. */
inline float3 svm_blackbody(float kelvin)
{
    if (isnan(kelvin)) return (float3)(0.0f);  /* Cycles' fit gives NaN, which its final max turns black */
    float t = clamp(kelvin, 800.0f, 12000.0f);
    const float c2 = 1.4388e4f;  /* second radiation constant, um K */
    float3 xyz = (float3)(0.0f);
    for (int i = 0; i < SVM_CIE_COUNT; ++i) {
        float um = (SVM_CIE_FIRST_NM + SVM_CIE_STEP_NM * (float)i) * 1e-3f;
        float l2 = um * um;
        float radiance = 1.0f / (l2 * l2 * um * (exp(c2 / (um * t)) - 1.0f));
        xyz += radiance * svm_cie_entry(i);
    }
    float3 rgb = svm_xyz_to_rec709(xyz);
    float y = dot(rgb, (float3)(0.2126729f, 0.7151522f, 0.0721750f));
    return fmax(rgb / y, (float3)(0.0f));
}

#endif
