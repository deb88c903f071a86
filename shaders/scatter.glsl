// scatter.glsl: the three lobes of a material. Each returns false when the
// path ends (absorbed); otherwise it sets the new direction and multiplies the
// throughput by the lobe's weight (its BSDF * cos / pdf).

// Exact unpolarised Fresnel reflectance of a smooth dielectric interface, for
// light arriving at cos_i from the side of index eta_i. Returns 1 under total
// internal reflection. cos_t is the cosine of the transmitted direction.
float fresnel_dielectric(float cos_i, float eta_i, float eta_t, out float cos_t) {
  float sin_i2 = max(0.0, 1.0 - cos_i * cos_i);
  float ratio = eta_i / eta_t;
  float sin_t2 = ratio * ratio * sin_i2;
  if (sin_t2 >= 1.0) {
    cos_t = 0.0;
    return 1.0;
  }
  cos_t = sqrt(1.0 - sin_t2);
  float rs = (eta_i * cos_i - eta_t * cos_t) / (eta_i * cos_i + eta_t * cos_t);
  float rp = (eta_t * cos_i - eta_i * cos_t) / (eta_t * cos_i + eta_i * cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

// Cosine-weighted Lambertian: n + a uniform unit vector is cosine-distributed
// about n, so the weight is the albedo alone.
void scatter_diffuse(vec3 n, vec3 albedo, inout uint rng, out vec3 dir, inout vec3 throughput) {
  vec3 d = n + random_unit_vector(rng);
  float len2 = dot(d, d);
  dir = len2 > 1e-12 ? d * inversesqrt(len2) : n;
  throughput *= albedo;
}

bool scatter_metal(vec3 dir_in, vec3 n, vec3 albedo, float fuzz, inout uint rng, out vec3 dir,
                   inout vec3 throughput) {
  vec3 r = reflect(dir_in, n);
  if (fuzz > 0.0) r = normalize(r + fuzz * random_in_unit_sphere(rng));
  dir = r;
  throughput *= albedo;
  return dot(r, n) > 0.0;  // fuzz pushed it below the surface: absorbed
}

// Reflect with probability F, else refract. n faces the incoming ray. Radiance
// is scaled by (eta_i / eta_t)^2 on refraction (radiance compresses in a denser
// medium); a path that enters and leaves an object gets the factor 1.
void scatter_dielectric(vec3 dir_in, vec3 n, bool entering, float ior, inout uint rng, out vec3 dir,
                        inout vec3 throughput) {
  float eta_i = entering ? 1.0 : ior;
  float eta_t = entering ? ior : 1.0;
  float cos_i = min(1.0, -dot(dir_in, n));
  float cos_t;
  float F = fresnel_dielectric(cos_i, eta_i, eta_t, cos_t);
  if (rng_next(rng) < F) {
    dir = reflect(dir_in, n);
  } else {
    float ratio = eta_i / eta_t;
    dir = normalize(ratio * dir_in + (ratio * cos_i - cos_t) * n);
    throughput *= ratio * ratio;
  }
}
