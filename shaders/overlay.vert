// Overlays (muscle lines and zones, sphincter ellipses, feature points). Each overlay point carries the
// deformation inputs of where it sits: an insertion or feature point those of its skin vertex, so it moves
// with the skin; a muscle origin or an ellipse only the head weight, so it rides the skull.
#include "deform.glsl"

in vec3 in_point;
in uvec2 in_bits;
in vec4 in_mask_a;
in vec4 in_mask_b;
in vec4 in_mask_c;
in vec4 in_mask_d;
in vec4 in_hinge_w;
in vec4 in_hinge_w_lo;
in vec3 in_rigid_w;
in vec3 in_rigid_w_lo;
in uvec2 in_bulge_ids;
in vec3 in_bulge_a;
in vec3 in_bulge_b;
in vec4 in_color;

uniform mat4 u_mvp;
uniform float u_point_size;

out vec4 v_color;

void main() {
    mat4 masks = mat4(in_mask_a, in_mask_b, in_mask_c, in_mask_d);  // 16 mask slots
    vec3 p = vec3(deform_point(real3(in_point), in_bits, masks, in_hinge_w, in_hinge_w_lo,
                   in_rigid_w, in_rigid_w_lo, in_bulge_ids, in_bulge_a, in_bulge_b));
    v_color = in_color;
    gl_PointSize = u_point_size;
    gl_Position = u_mvp * vec4(p, 1.0);
}
