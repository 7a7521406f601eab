// Fragment stage: writes premultiplied colour, so that "over" blending with
// glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA) composites colour and alpha alike; the read-back
// divides by alpha again for straight-alpha PNG.

#if SHADE_PER_VERTEX
in vec4 v_colour;
#else
in vec3 v_eye_position;
in vec3 v_eye_normal;
#endif

layout(location = 0) out vec4 f_colour;

void main() {
#if SHADE_PER_VERTEX
    vec4 colour = v_colour;
#else
    vec4 colour = shade(v_eye_position, v_eye_normal);
#endif
    f_colour = vec4(colour.rgb * colour.a, colour.a);
}
