// Vertex stage. SHADE_PER_VERTEX 1: Gouraud, the lighting evaluated here as the reference
// per-vertex shader does; 0: the eye-space position and normal are passed on for the fragment
// stage to light.

layout(location = 0) in vec3 a_position; // object space, re-centred on the object's box
layout(location = 1) in vec3 a_normal;   // object space

uniform mat4 u_model_view;
uniform mat4 u_projection;
uniform mat3 u_normal_matrix; // inverse transpose of the model view, up to a positive factor

#if SHADE_PER_VERTEX
out vec4 v_colour;
#else
out vec3 v_eye_position;
out vec3 v_eye_normal;
#endif

void main() {
    vec4 eye = u_model_view * vec4(a_position, 1.0);
    vec3 normal = u_normal_matrix * a_normal;
#if SHADE_PER_VERTEX
    v_colour = shade(eye.xyz, normal);
#else
    v_eye_position = eye.xyz;
    v_eye_normal = normal;
#endif
    gl_Position = u_projection * eye;
}
