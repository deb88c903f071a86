// random.glsl: counter-based random numbers. A sample's stream is a pure
// function of (seed, frame, pixel, sample), so renders are reproducible.

// PCG hash (Jarzynski and Olano, "Hash Functions for GPU Rendering", 2020).
uint pcg_hash(uint v) {
  uint state = v * 747796405u + 2891336453u;
  uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

uint rng_init(uint seed, uint frame, uint pixel, uint sample_index) {
  return pcg_hash(seed ^ pcg_hash(frame ^ pcg_hash(pixel ^ pcg_hash(sample_index))));
}

// Uniform in [0, 1): the top 24 bits, so 1.0 is never returned.
float rng_next(inout uint state) {
  state = state * 747796405u + 2891336453u;
  uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  word = (word >> 22u) ^ word;
  return float(word >> 8u) * (1.0 / 16777216.0);
}

const float kPi = 3.14159265358979;

vec3 random_unit_vector(inout uint rng) {
  float z = 1.0 - 2.0 * rng_next(rng);
  float phi = 2.0 * kPi * rng_next(rng);
  float r = sqrt(max(0.0, 1.0 - z * z));
  return vec3(r * cos(phi), r * sin(phi), z);
}

vec3 random_in_unit_sphere(inout uint rng) {
  // Radius by the cube root of a uniform variable gives a uniform volume density.
  return random_unit_vector(rng) * pow(rng_next(rng), 1.0 / 3.0);
}
