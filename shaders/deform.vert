// Deformation pass: one vertex in, its deformed position out, captured by transform feedback into the
// position buffer the draw, picking and export all read (TECH_NOTES: deform once per change, not per frame).
//
// The rest position arrives as a float pair (in_rest + in_rest_lo = the float64 rest position) and the
// result leaves as one (v_position + v_position_lo): with MIEN_FP64 the pair carries ~48 bits, which the
// normal pass needs at sharp ridges (see deform.glsl). Drawing reads v_position alone.
#include "deform.glsl"

in vec3 in_rest;
in vec3 in_rest_lo;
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

out vec3 v_position;
out vec3 v_position_lo;

void main() {
    real3 rest = real3(in_rest) + real3(in_rest_lo);
    mat4 masks = mat4(in_mask_a, in_mask_b, in_mask_c, in_mask_d);  // 16 mask slots
    real3 p = deform_point(rest, in_bits, masks, in_hinge_w, in_hinge_w_lo,
                   in_rigid_w, in_rigid_w_lo, in_bulge_ids, in_bulge_a, in_bulge_b);
    v_position = vec3(p);
    v_position_lo = vec3(p - real3(v_position));
}
