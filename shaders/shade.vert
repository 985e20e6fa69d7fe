// Drawing pass. Normally positions and normals come from the buffers the deformation and normal passes
// filled (deform once per change). With DEFORM_IN_DRAW the whole muscle loop runs here instead, every
// frame, with rest normals: only the benchmark builds that variant, to measure what the buffer saves.
#ifdef DEFORM_IN_DRAW
#include "deform.glsl"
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
#elif defined MIEN_GATHER
// A face with UVs and materials is drawn from its own draw vertices, split at UV seams and material
// borders: draw vertex i copies face vertex in_source, whose deformed position and normal are fetched
// from textures copied (on the GPU) from the deformation's buffers.
in int in_source;
uniform sampler2D u_positions;  // (hi, lo) float triples, two texels per face vertex
uniform sampler2D u_normals;    // normal + crease, one texel per face vertex
const int GATHER_WIDTH = 4096;  // app/render/topology.py TEXTURE_WIDTH
#else
in vec3 in_position;
#endif
#ifndef MIEN_GATHER
in vec3 in_normal;
#endif
#ifdef DEFORM_IN_DRAW
const float in_crease = 0.0;
#elif !defined MIEN_GATHER
in float in_crease;  // concavity of the deformed surface, from the normal pass
#endif
#ifdef MIEN_GATHER
in vec2 in_uv;
in int in_mat;       // index into the face's source materials (u_mat_color), -1 for none
#endif
// MIEN_WRINKLES, the variant drawn while some wrinkle region is active (facecore/wrinkles.py): the
// wrinkle pass's amplitude per slot, and each slot's pattern coordinates (s, t), slots 0-1 in _a and 2-3
// in _b, fixed on the rest mesh so the lines ride the skin. Never with DEFORM_IN_DRAW.
#ifdef MIEN_WRINKLES
#ifdef MIEN_GATHER
uniform sampler2D u_wrinkle_amp;  // the wrinkle pass's amplitudes, one texel per face vertex
#else
in vec4 in_wrinkle;
#endif
in vec4 in_wphase_a;
in vec4 in_wphase_b;
out vec4 v_wrinkle;
out vec4 v_wphase_a;
out vec4 v_wphase_b;
#endif
in vec3 in_rest;
in ivec2 in_material;  // (part label into facecore.face.PARTS, eye slot 0/1 or -1)

uniform mat4 u_mvp;
uniform mat4 u_view;
// The plain and the wrinkle program draw neighbouring triangles of one mesh (app/render/renderer.py draws
// each triangle with the one its wrinkle regions call for): their shared edges must rasterise alike.
invariant gl_Position;

const int MAX_PARTS = 32;
uniform vec3 u_part_color[MAX_PARTS];

out vec3 v_world;
out vec3 v_normal_view;
out vec3 v_pos_view;
out vec3 v_rest;
out vec3 v_albedo;
out float v_crease;  // interpolated, so the colour changes softly across a label border (lips, lids)
out vec2 v_uv;
flat out int v_label;
flat out int v_eye;
flat out int v_mat;

void main() {
#ifdef DEFORM_IN_DRAW
    mat4 masks = mat4(in_mask_a, in_mask_b, in_mask_c, in_mask_d);  // 16 mask slots
    vec3 p = vec3(deform_point(real3(in_rest), in_bits, masks, in_hinge_w, in_hinge_w_lo,
                   in_rigid_w, in_rigid_w_lo, in_bulge_ids, in_bulge_a, in_bulge_b));
    vec3 nrm = in_normal;
    float crease = in_crease;
#elif defined MIEN_GATHER
    int k = 2 * in_source;
    vec3 p = texelFetch(u_positions, ivec2(k % GATHER_WIDTH, k / GATHER_WIDTH), 0).xyz
           + texelFetch(u_positions, ivec2((k + 1) % GATHER_WIDTH, (k + 1) / GATHER_WIDTH), 0).xyz;
    vec4 nc = texelFetch(u_normals, ivec2(in_source % GATHER_WIDTH, in_source / GATHER_WIDTH), 0);
    vec3 nrm = nc.xyz;
    float crease = nc.w;
#else
    vec3 p = in_position;
    vec3 nrm = in_normal;
    float crease = in_crease;
#endif
#ifdef MIEN_GATHER
    v_uv = in_uv;
    v_mat = in_mat;
#else
    v_uv = vec2(0.0);
    v_mat = -1;
#endif
    v_world = p;
    v_rest = in_rest;
    v_crease = crease;
#ifdef MIEN_WRINKLES
#ifdef MIEN_GATHER
    v_wrinkle = texelFetch(u_wrinkle_amp, ivec2(in_source % GATHER_WIDTH, in_source / GATHER_WIDTH), 0);
#else
    v_wrinkle = in_wrinkle;
#endif
    v_wphase_a = in_wphase_a;
    v_wphase_b = in_wphase_b;
#endif
    v_label = clamp(in_material.x, 0, MAX_PARTS - 1);
    v_eye = in_material.y;
    v_albedo = pow(u_part_color[v_label], vec3(2.2));  // sRGB albedo to linear
    v_pos_view = (u_view * vec4(p, 1.0)).xyz;
    v_normal_view = mat3(u_view) * nrm;  // the view matrix is a rigid motion: no inverse-transpose
    gl_Position = u_mvp * vec4(p, 1.0);
}
