// Deformation pass: one vertex in, its deformed position out, captured by transform feedback into the
// position buffer the draw, picking and export all read (TECH_NOTES: deform once per change, not per frame).
#include "deform.glsl"

in vec3 in_rest;
in uvec2 in_linear;
in vec4 in_mask_a;
in vec4 in_mask_b;
in vec4 in_hinge_w;
in vec3 in_rigid_w;

out vec3 v_position;

void main() {
    v_position = deform_point(in_rest, in_linear, in_mask_a, in_mask_b, in_hinge_w, in_rigid_w);
}
