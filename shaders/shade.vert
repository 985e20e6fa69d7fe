// Drawing pass. Normally positions and normals come from the buffers the deformation and normal passes
// filled (deform once per change). With DEFORM_IN_DRAW the whole muscle loop runs here instead, every
// frame, with rest normals: only the benchmark builds that variant, to measure what the buffer saves.
#ifdef DEFORM_IN_DRAW
#include "deform.glsl"
in uvec3 in_bits;
in vec4 in_mask_a;
in vec4 in_mask_b;
in vec4 in_hinge_dw;
in vec3 in_rigid_dw;
#else
in vec3 in_position;
#endif
in vec3 in_normal;
in vec3 in_rest;
in int in_label;

uniform mat4 u_mvp;
uniform mat4 u_view;

out vec3 v_world;
out vec3 v_normal_view;
out vec3 v_pos_view;
out vec3 v_rest;
flat out int v_label;

void main() {
#ifdef DEFORM_IN_DRAW
    vec3 p = vec3(deform_point(real3(in_rest), in_bits, in_mask_a, in_mask_b, in_hinge_dw, in_rigid_dw));
#else
    vec3 p = in_position;
#endif
    v_world = p;
    v_rest = in_rest;
    v_label = in_label;
    v_pos_view = (u_view * vec4(p, 1.0)).xyz;
    v_normal_view = mat3(u_view) * in_normal;  // the view matrix is a rigid motion: no inverse-transpose
    gl_Position = u_mvp * vec4(p, 1.0);
}
