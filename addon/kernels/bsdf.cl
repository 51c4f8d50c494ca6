/* Surface scattering. For now the Lambertian diffuse lobe: f = albedo / pi. */
#ifndef CLRT_BSDF_CL
#define CLRT_BSDF_CL

/* A cosine-distributed direction about unit n (pdf = cos / pi), so the Lambert weight f cos / pdf = albedo. */
inline float3 sample_cosine_hemisphere(float3 n, float u1, float u2)
{
    float3 t, b;
    orthonormal_basis(n, &t, &b);
    float r = sqrt(u1);
    float phi = 2.0f * CLRT_PI * u2;
    float z = sqrt(fmax(0.0f, 1.0f - u1));
    return normalize(r * cos(phi) * t + r * sin(phi) * b + z * n);
}

#endif
