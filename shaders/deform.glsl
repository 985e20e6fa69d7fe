// SPEC.md section 2 on the GPU: the same deformation as facecore/deform.py, step for step.
//
// Included by deform.vert (transform feedback into the position buffer), shade.vert (only in the
// DEFORM_IN_DRAW benchmark variant) and overlay.vert (muscle lines and feature points ride the face).
// Every uniform here is written by app/render/packing.py:pack_rig; tests/test_gpu_packing.py checks that
// the names declared below are exactly the names the packing writes.
//
// Per-vertex inputs are passed as arguments to deform_point() rather than declared here, so a caller can
// deform points that are not mesh vertices (an overlay's muscle origin rides the head only).
//
// Precision. With MIEN_FP64 (GL 4.0, what the renderer uses wherever the context has it) every position
// (rest, origins, pivots, the point being rotated) is a double, while directions, angles and the muscle
// factors stay float. Why: float32 world coordinates round each vertex independently by ~1e-8 m, and at
// the sharp ridges of the teeth, where incident triangle normals almost cancel, that alone turns the
// normal by 2e-3. Errors of the float trigonometry are the same for every vertex with the same weight, so
// they rotate whole parts by a hair and leave their shape, and so their normals, intact. The caller gets
// positions as a float pair hi + lo (deform.vert), exact to ~1e-15 m.
#ifdef MIEN_FP64
#define real double
#define real3 dvec3
#else
#define real float
#define real3 vec3
#endif

// N_CONTROLS and CTRL_<NAME> (each control's index in the face state) are #defined by the loader
// (app/render/glsl.py) from facecore.controls, so the shader cannot drift from the Python order.
const int N_MUSCLES = 23;
const int N_SPHINCTERS = 3;
const float HALF_PI = 1.57079632679489661923;

// The raw face state and the control ranges: the shader clamps, exactly like facecore.controls.clamp.
uniform float u_controls[N_CONTROLS];
uniform float u_lo[N_CONTROLS];
uniform float u_hi[N_CONTROLS];

// 1. The 23 linear (Waters) muscles in facecore.controls.MUSCLE_NAMES order. u_muscle_mask indexes the
// per-vertex masks (mask_a.xyzw, mask_b.xyzw); -1 marks a muscle the rig does not have.
uniform real3 u_origin[N_MUSCLES];
uniform real3 u_insertion[N_MUSCLES];
uniform float u_zone_rad[N_MUSCLES];
uniform float u_falloff_start[N_MUSCLES];
uniform float u_falloff_end[N_MUSCLES];
uniform int u_muscle_mask[N_MUSCLES];
uniform int u_muscle_control[N_MUSCLES];

// 2. Sphincters in facecore.controls.SPHINCTER_NAMES order. u_sph_frame holds the frame's rows as columns
// (the packing uploads the row-major matrix), so q = frame @ v is `v * u_sph_frame[s]`.
uniform real3 u_sph_centre[N_SPHINCTERS];
uniform mat3 u_sph_frame[N_SPHINCTERS];
uniform vec2 u_sph_semi_axes[N_SPHINCTERS];
uniform float u_sph_depth[N_SPHINCTERS];
uniform float u_sph_squeeze[N_SPHINCTERS];
uniform float u_sph_pucker[N_SPHINCTERS];
uniform int u_sph_mask[N_SPHINCTERS];
uniform int u_sph_control[N_SPHINCTERS];

// 3. Jaw: a weighted hinge (weight: bit 0 of bits.z + hinge_dw.x) plus a translation in mouth widths.
uniform int u_has_jaw;
uniform real3 u_jaw_pivot;
uniform vec3 u_jaw_axis;
uniform float u_jaw_angle_rad;
uniform vec3 u_jaw_thrust_axis;
uniform vec3 u_jaw_slide_axis;
uniform float u_mouth_width;

// 4. Eyelids, two slots in the rig's own order (weights: bits 1, 2 + hinge_dw.y, .z); u_lid_control is the index
// of the closure control driving each slot, -1 for an empty slot.
uniform real3 u_lid_pivot[2];
uniform vec3 u_lid_axis[2];
uniform float u_lid_angle_rad[2];
uniform int u_lid_control[2];

// 5. Eyeballs, two slots in the rig's order (weights: bits 4, 5 + rigid_dw.x, .y): pitch, then yaw.
uniform real3 u_eye_centre[2];
uniform vec3 u_eye_pitch_axis[2];
uniform vec3 u_eye_yaw_axis[2];
uniform int u_eye_pitch_control[2];
uniform int u_eye_yaw_control[2];

// 6. Tongue: a weighted hinge (weight: bit 3 + hinge_dw.w) whose root and axis ride on the jaw.
uniform int u_has_tongue;
uniform real3 u_tongue_pivot;
uniform vec3 u_tongue_axis;
uniform float u_tongue_angle_rad;

// 7. Head: columns of u_head_frame are the pitch (x), yaw (y) and roll (z) axes; weight: bit 6 + rigid_dw.z.
uniform int u_has_head;
uniform real3 u_head_pivot;
uniform mat3 u_head_frame;

float control(int i) {
    // facecore.deform clamps the whole state before anything else; so does every use here.
    return clamp(u_controls[i], u_lo[i], u_hi[i]);
}

float mask_value(int m, vec4 mask_a, vec4 mask_b) {
    return m < 4 ? mask_a[m] : mask_b[m - 4];
}

// Rodrigues rotation of p about the line through pivot along axis by (k + e) * theta radians, where k + e
// is the vertex's weight: k its nearest integer (0 or 1), e the small rest (facecore.deform.rotate with the
// weighted angle of weighted_rotations). Why split: the trigonometry of k * theta is the same for every
// vertex, so a part turned by a weight of 0.999 keeps its exact shape, while the float rounding of
// e * theta is tiny because e is. cos and sin of the sum follow from the angle-addition formulas in real
// precision; 1 - cos is taken as 2 sin^2(x / 2), accurate for small angles.
real3 rotate_weighted(real3 p, real3 pivot, vec3 axis, float k, float e, float theta) {
    float a = k * theta;
    float b = e * theta;
    float ha = sin(0.5 * a);
    float hb = sin(0.5 * b);
    real omc_a = real(2.0 * ha * ha);
    real omc_b = real(2.0 * hb * hb);
    real sa = real(sin(a));
    real sb = real(sin(b));
    real ca = 1.0 - omc_a;
    real s = sa * (1.0 - omc_b) + ca * sb;
    real omc = omc_a + ca * omc_b + sa * sb;  // 1 - cos(a + b)
    real3 kk = real3(normalize(axis));
    real3 v = p - pivot;
    return pivot + v * (1.0 - omc) + cross(kk, v) * s + kk * (dot(kk, v) * omc);
}

real3 rotate_about(real3 p, real3 pivot, vec3 axis, float ang) {
    return rotate_weighted(p, pivot, axis, 1.0, 0.0, ang);
}

float bit(uint bits, int i) {
    return float((bits >> uint(i)) & 1u);
}

// atan(y / x) for y >= 0, in [0, pi], to ~1e-7: Cephes' atanf (range reduction to |t| <= tan(pi/8), then
// a minimax polynomial). Not the built-in atan: llvmpipe's is off by up to 3e-6 rad, which moves skin by
// 1e-7 m and shows in the normals (the same reason TECH_NOTES gives for avoiding its acos).
float atan_unit(float t) {
    float base = 0.0;
    if (t > 2.414213562373095) {
        base = HALF_PI;
        t = -1.0 / t;
    } else if (t > 0.4142135623730950) {
        base = 0.5 * HALF_PI;
        t = (t - 1.0) / (t + 1.0);
    }
    float z = t * t;
    return base + ((((8.05374449538e-2 * z - 1.38776856032e-1) * z + 1.99777106478e-1) * z
                    - 3.33329491539e-1) * z * t + t);
}

float atan2_upper(float y, float x) {
    if (x > 0.0) {
        return atan_unit(y / x);
    }
    if (x < 0.0) {
        return 2.0 * HALF_PI - atan_unit(y / -x);
    }
    return HALF_PI;
}

// facecore.deform.muscle_field for one muscle and one rest point, per unit contraction.
vec3 muscle_field(real3 rest, int m) {
    vec3 axis = vec3(u_insertion[m] - u_origin[m]);
    float len = length(axis);
    vec3 axis_u = axis / len;
    vec3 rel = vec3(rest - u_origin[m]);  // the difference in double, then float: small and exact enough
    float dist = length(rel);
    float falloff_start = u_falloff_start[m];
    float falloff_end = u_falloff_end[m];
    float zone = u_zone_rad[m];
    // Outside the falloff end the radial factor is 0: skip the trigonometry (most of the face, most muscles).
    if (dist <= 0.0 || dist >= falloff_end) {
        return vec3(0.0);
    }
    vec3 n = rel / dist;
    float cos_b = clamp(dot(n, axis_u), -1.0, 1.0);
    // beta from atan(|sin|, cos) as facecore does, never acos: llvmpipe's acos is off by up to 1.6e-4 rad
    // (TECH_NOTES). |sin| from the cross product keeps float32 accurate near beta = 0, where 1 - cos^2
    // cancels.
    float sin_b = length(cross(n, axis_u));
    float beta = atan2_upper(sin_b, cos_b);
    float ang = beta < zone ? cos(beta / zone * HALF_PI) : 0.0;
    float rad;
    if (dist < falloff_start) {
        rad = cos((1.0 - dist / falloff_start) * HALF_PI);
    } else if (dist < falloff_end) {
        rad = cos((dist - falloff_start) / (falloff_end - falloff_start) * HALF_PI);
    } else {
        rad = 0.0;
    }
    return n * (-len * ang * rad);
}

// facecore.deform.sphincter_field for one sphincter and one rest point, per unit contraction.
vec3 sphincter_field(real3 rest, int s) {
    vec3 q = vec3(rest - u_sph_centre[s]) * u_sph_frame[s];
    vec2 ab = u_sph_semi_axes[s];
    float e = sqrt((q.x / ab.x) * (q.x / ab.x) + (q.y / ab.y) * (q.y / ab.y));
    float depth = u_sph_depth[s];
    if (!(e < 1.0 && abs(q.z) < depth)) {
        return vec3(0.0);
    }
    float f = (1.0 - e) * cos(min(abs(q.z) / depth, 1.0) * HALF_PI);
    vec3 local = vec3(-u_sph_squeeze[s] * f * q.x, -u_sph_squeeze[s] * f * q.y, u_sph_pucker[s] * f);
    return u_sph_frame[s] * local;
}

// The whole of SPEC.md section 2 for one point.
//   bits.x: bit m set where muscle m can move the point (within its falloff end and zone, mask non-zero),
//   bits.y: likewise bit s for sphincter s. Both are precomputed from the rest pose by the packing; a clear
//     bit's field is exactly 0 there, so skipping it changes nothing, and the loops run only over the few
//     muscles that reach the point (a shader's branches do not skip work on SIMD hardware such as
//     llvmpipe, but a shorter loop does).
//   bits.z: the nearest integer k (0 or 1) of each rigid weight, bits 0-6 = jaw, lid slot 0, lid slot 1,
//     tongue, eye slot 0, eye slot 1, head; hinge_dw = (jaw, lid 0, lid 1, tongue) and
//     rigid_dw = (eye 0, eye 1, head) hold the weights minus k (see rotate_weighted).
//   mask_a/mask_b: the point's value of each rig mask.
int lowest_bit(uint bits) {
    // Index of the lowest set bit: log2 of a power of two is exact in float32 (GLSL 3.30 has no findLSB).
    uint low = bits & (~bits + 1u);
    return int(log2(float(low)) + 0.5);
}

real3 deform_point(real3 rest, uvec3 bits_in, vec4 mask_a, vec4 mask_b, vec4 hinge_dw, vec3 rigid_dw) {
    // 1-2. Linear part: every field from the rest position, summed (order-free, linear in c).
    vec3 disp = vec3(0.0);
    uint bits = bits_in.x;
    while (bits != 0u) {
        int m = lowest_bit(bits);
        bits &= bits - 1u;
        int mk = u_muscle_mask[m];
        float c = control(u_muscle_control[m]);
        if (mk < 0 || c == 0.0) {
            continue;
        }
        float w = mask_value(mk, mask_a, mask_b);
        disp += c * w * muscle_field(rest, m);
    }
    bits = bits_in.y;
    while (bits != 0u) {
        int s = lowest_bit(bits);
        bits &= bits - 1u;
        int mk = u_sph_mask[s];
        float c = control(u_sph_control[s]);
        if (mk < 0 || c == 0.0) {
            continue;
        }
        float w = mask_value(mk, mask_a, mask_b);
        disp += c * w * sphincter_field(rest, s);
    }
    // The displacement is small (centimetres): float is exact enough for it, the sum is taken in real.
    real3 p = rest + real3(disp);

    // 3. Jaw: rotate about the hinge by weight * J1 * angle, then translate by weight * shift.
    uint kb = bits_in.z;
    real3 tongue_pivot = u_tongue_pivot;
    vec3 tongue_axis = u_tongue_axis;
    if (u_has_jaw != 0) {
        float j_open = control(CTRL_JAW_OPEN);
        vec3 shift = (control(CTRL_JAW_THRUST) * u_jaw_thrust_axis
                      + control(CTRL_JAW_SLIDE) * u_jaw_slide_axis) * u_mouth_width;
        float full = j_open * u_jaw_angle_rad;
        p = rotate_weighted(p, u_jaw_pivot, u_jaw_axis, bit(kb, 0), hinge_dw.x, full);
        p += real3((bit(kb, 0) + hinge_dw.x) * shift);
        // The tongue rides on the jaw: its root and axis move like a fully weighted jaw vertex.
        tongue_pivot = rotate_about(u_tongue_pivot, u_jaw_pivot, u_jaw_axis, full) + real3(shift);
        tongue_axis = vec3(rotate_about(real3(u_tongue_axis), real3(0.0), u_jaw_axis, full));
    }
    // 4. Eyelids: closure times the rest opening angle, in the rig's order.
    for (int k = 0; k < 2; ++k) {
        if (u_lid_control[k] < 0) {
            continue;
        }
        float dw = k == 0 ? hinge_dw.y : hinge_dw.z;
        float theta = control(u_lid_control[k]) * u_lid_angle_rad[k];
        p = rotate_weighted(p, u_lid_pivot[k], u_lid_axis[k], bit(kb, 1 + k), dw, theta);
    }
    // 5. Eyeballs: pitch, then yaw about the fixed vertical axis, each scaled by the eye weight.
    for (int k = 0; k < 2; ++k) {
        if (u_eye_pitch_control[k] < 0) {
            continue;
        }
        float dw = k == 0 ? rigid_dw.x : rigid_dw.y;
        float kw = bit(kb, 4 + k);
        float pitch = radians(control(u_eye_pitch_control[k]));
        float yaw = radians(control(u_eye_yaw_control[k]));
        p = rotate_weighted(p, u_eye_centre[k], u_eye_pitch_axis[k], kw, dw, pitch);
        p = rotate_weighted(p, u_eye_centre[k], u_eye_yaw_axis[k], kw, dw, yaw);
    }
    // 6. Tongue: the tip turns up about the (jaw-carried) root.
    if (u_has_tongue != 0) {
        float theta = control(CTRL_TONGUE_RAISE) * u_tongue_angle_rad;
        p = rotate_weighted(p, tongue_pivot, tongue_axis, bit(kb, 3), hinge_dw.w, theta);
    }
    // 7. Head: R_y(yaw) R_x(pitch) R_z(roll) about FDP 7.1, i.e. roll first, each angle times the weight.
    if (u_has_head != 0) {
        float kw = bit(kb, 6);
        float dw = rigid_dw.z;
        p = rotate_weighted(p, u_head_pivot, u_head_frame[2], kw, dw, radians(control(CTRL_HEAD_ROLL)));
        p = rotate_weighted(p, u_head_pivot, u_head_frame[0], kw, dw, radians(control(CTRL_HEAD_PITCH)));
        p = rotate_weighted(p, u_head_pivot, u_head_frame[1], kw, dw, radians(control(CTRL_HEAD_YAW)));
    }
    return p;
}
