// The lighting equation of docs/protocol.md section 3, shared by the vertex-shaded and the
// fragment-shaded programs. The renderer prepends a #version line and the variant's
// definitions (shader_variant.cpp):
//   LIGHT_COUNT         number of lights, >= 0
//   ORTHOGRAPHIC        1: V = (0, 0, 1); 0: V = normalize(-P)
//   MODEL_PHONG         1: reflection vector R; 0: Blinn-Phong halfway vector H
//   CLAMP_COLOUR        1: clamp RGB to [0, 1] where evaluated; 0 for float output
//   SUM_LIGHTS(P, N, V, has_normal)  the sum over the lights, one call per light with its kind
//                       spelled out as constants, so no light pays for a term it lacks
// Everything here is eye space.

uniform vec3 u_base_colour; // emission + global ambient * k_a
uniform float u_shininess;
uniform float u_alpha;      // the material's diffuse alpha

#if LIGHT_COUNT > 0
uniform vec4 u_light_position[LIGHT_COUNT]; // eye space; w = 0: directional towards xyz
uniform vec3 u_light_attenuation[LIGHT_COUNT];
uniform vec3 u_spot_direction[LIGHT_COUNT]; // eye space, unit
uniform float u_spot_cos_cutoff[LIGHT_COUNT];
uniform float u_spot_exponent[LIGHT_COUNT];
uniform vec3 u_ambient_product[LIGHT_COUNT];  // I_a * k_a
uniform vec3 u_diffuse_product[LIGHT_COUNT];  // I_d * k_d
uniform vec3 u_specular_product[LIGHT_COUNT]; // I_s * k_s
#endif

// x^y with 0^0 = 1 (docs/protocol.md section 3), where GLSL's pow is undefined for x = 0, y <= 0.
float power(float x, float y) {
    if (y == 0.0) {
        return 1.0;
    }
    return x <= 0.0 ? 0.0 : pow(x, y);
}

#if LIGHT_COUNT > 0
vec3 light_term(int i, vec3 P, vec3 N, vec3 V, bool has_normal, bool directional,
                bool attenuated, bool spotlight) {
    vec3 L;
    float factor = 1.0;
    if (directional) {
        L = normalize(u_light_position[i].xyz);
    } else {
        vec3 to_light = u_light_position[i].xyz - P;
        float d = length(to_light);
        // A light exactly at the point: L = N (docs/protocol.md section 3). 1e-6 relative is the
        // float resolution of the eye-space position.
        L = d > 1e-6 * max(length(P), 1.0) ? to_light / d : N;
        if (attenuated) {
            vec3 k = u_light_attenuation[i];
            factor = 1.0 / (k.x + d * (k.y + d * k.z));
        }
        if (spotlight) {
            float c = dot(-L, u_spot_direction[i]);
            factor *= c >= u_spot_cos_cutoff[i] ? power(max(c, 0.0), u_spot_exponent[i]) : 0.0;
        }
    }
    vec3 colour = u_ambient_product[i];
    if (has_normal) {
        float n_dot_l = dot(N, L);
        colour += max(n_dot_l, 0.0) * u_diffuse_product[i];
        if (n_dot_l > 0.0) {
#if MODEL_PHONG
            vec3 R = 2.0 * n_dot_l * N - L;
            colour += power(max(dot(R, V), 0.0), u_shininess) * u_specular_product[i];
#else
            vec3 half_sum = L + V;
            float half_length = length(half_sum);
            // L + V ~ 0: no halfway vector, no specular term (docs/protocol.md section 3).
            if (half_length > 1e-6) {
                float n_dot_h = dot(N, half_sum / half_length);
                colour += power(max(n_dot_h, 0.0), u_shininess) * u_specular_product[i];
            }
#endif
        }
    }
    return factor * colour;
}
#endif

// The colour at eye-space point P with eye-space normal N (not necessarily unit).
vec4 shade(vec3 P, vec3 N_in) {
    float n_length = length(N_in);
    // A normal that is zero after transformation (a singular transform): only emission and
    // ambient terms (docs/protocol.md section 3).
    bool has_normal = n_length > 0.0 && !isinf(n_length);
    vec3 N = has_normal ? N_in / n_length : vec3(0.0, 0.0, 1.0);
#if ORTHOGRAPHIC
    vec3 V = vec3(0.0, 0.0, 1.0);
#else
    float p_length = length(P);
    vec3 V = p_length > 0.0 ? -P / p_length : vec3(0.0, 0.0, 1.0);
#endif
    vec3 colour = u_base_colour;
    colour += SUM_LIGHTS(P, N, V, has_normal);
#if CLAMP_COLOUR
    colour = clamp(colour, 0.0, 1.0);
#endif
    return vec4(colour, u_alpha);
}
