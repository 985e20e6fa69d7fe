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
#define DEG 1.74532925199432957692e-2lf
#else
#define real float
#define real3 vec3
#define DEG 1.74532925199432957692e-2
#endif

// N_CONTROLS and CTRL_<NAME> (each control's index in the face state) are #defined by the loader
// (app/render/glsl.py) from facecore.controls, so the shader cannot drift from the Python order.
const int N_MUSCLES = 23;
const int N_SPHINCTERS = 3;
const float HALF_PI = 1.57079632679489661923;

// The raw face state and the control ranges (real: double with MIEN_FP64, so a control reaches the angles
// exactly): the shader clamps, exactly like facecore.controls.clamp.
uniform real u_controls[N_CONTROLS];
uniform real u_lo[N_CONTROLS];
uniform real u_hi[N_CONTROLS];

// 1. The 23 linear (Waters) muscles in facecore.controls.MUSCLE_NAMES order. u_muscle_mask indexes the
// per-vertex mask slots (masks: the in_mask_a..d columns); -1 marks a muscle the rig does not have.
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

// 2b. The skin's secondary motion (facecore/bulges.py): region r's weight is the sum over its drivers k
// of gain * control, linear in the controls like the muscles (the CPU folds it into the linear basis).
// Driver k of region r sits at r * BULGE_DRIVERS + k; u_bulge_control -1 marks no driver. The rig's
// secondary-motion scales are folded into the gains. N_BULGE_TABLE and BULGE_DRIVERS come from the loader.
uniform int u_bulge_control[N_BULGE_TABLE];
uniform float u_bulge_gain[N_BULGE_TABLE];

// 3. Jaw: a weighted hinge (weight hinge_w.x) plus a translation in mouth widths.
uniform int u_has_jaw;
uniform real3 u_jaw_pivot;
uniform vec3 u_jaw_axis;
uniform float u_jaw_angle_rad;
uniform vec3 u_jaw_thrust_axis;
uniform vec3 u_jaw_slide_axis;
uniform float u_mouth_width;

// 4. Eyelids, two slots in the rig's own order (weights hinge_w.y, hinge_w.z); u_lid_control is the index
// of the closure control driving each slot, -1 for an empty slot.
uniform real3 u_lid_pivot[2];
uniform vec3 u_lid_axis[2];
uniform float u_lid_angle_rad[2];
uniform int u_lid_control[2];

// 5. Eyeballs, two slots in the rig's order (weights rigid_w.x, rigid_w.y): pitch, then yaw.
uniform real3 u_eye_centre[2];
uniform vec3 u_eye_pitch_axis[2];
uniform vec3 u_eye_yaw_axis[2];
uniform int u_eye_pitch_control[2];
uniform int u_eye_yaw_control[2];

// 6. Tongue: a weighted hinge (weight hinge_w.w) whose root and axis ride on the jaw.
uniform int u_has_tongue;
uniform real3 u_tongue_pivot;
uniform vec3 u_tongue_axis;
uniform float u_tongue_angle_rad;

// 7. Head: columns of u_head_frame are the pitch (x), yaw (y) and roll (z) axes; weight rigid_w.z.
uniform int u_has_head;
uniform real3 u_head_pivot;
uniform mat3 u_head_frame;

real control(int i) {
    // facecore.deform clamps the whole state before anything else; so does every use here.
    return clamp(u_controls[i], u_lo[i], u_hi[i]);
}

float mask_value(int m, mat4 masks) {
    return masks[m >> 2][m & 3];  // slot m: column m / 4, component m % 4
}

#ifdef MIEN_FP64
// sin and cos in double precision (GLSL has them for float only): reduce to |r| <= pi/4 with a two-part
// pi/2, then Taylor polynomials (terms to r^15 / r^16: error below 1e-16 for |r| <= pi/4).
void sincos_real(double x, out double s, out double c) {
    const double PIO2_HI = 1.57079632679489655800lf;
    const double PIO2_LO = 6.12323399573676603587e-17lf;
    double q = floor(x / PIO2_HI + 0.5lf);
    double r = (x - q * PIO2_HI) - q * PIO2_LO;
    double r2 = r * r;
    double sp = r * (1.0lf + r2 * (-1.66666666666666666667e-1lf + r2 * (8.33333333333333333333e-3lf
              + r2 * (-1.98412698412698412698e-4lf + r2 * (2.75573192239858906526e-6lf
              + r2 * (-2.50521083854417187751e-8lf + r2 * (1.60590438368216145994e-10lf
              + r2 * (-7.64716373181981647590e-13lf))))))));
    double cp = 1.0lf + r2 * (-0.5lf + r2 * (4.16666666666666666667e-2lf + r2 * (-1.38888888888888888889e-3lf
              + r2 * (2.48015873015873015873e-5lf + r2 * (-2.75573192239858906526e-7lf
              + r2 * (2.08767569878680989792e-9lf + r2 * (-1.14707455977297247139e-11lf
              + r2 * 4.77947733238738529744e-14lf)))))));
    int quadrant = int(q) & 3;
    if (quadrant == 0) {
        s = sp;
        c = cp;
    } else if (quadrant == 1) {
        s = cp;
        c = -sp;
    } else if (quadrant == 2) {
        s = -sp;
        c = -cp;
    } else {
        s = -cp;
        c = sp;
    }
}
#else
void sincos_real(float x, out float s, out float c) {
    s = sin(x);
    c = cos(x);
}
#endif

// Rodrigues rotation of p about the line through pivot along axis by ang radians (facecore.deform.rotate).
// With MIEN_FP64 the angle (a weight times a control's angle) and its sine and cosine are doubles: float
// rounding of a per-vertex angle moves neighbouring vertices independently by ~1e-9 m, enough to turn the
// normal of a 25-micrometre sliver on a tooth ridge by 1e-3.
real3 rotate_about(real3 p, real3 pivot, vec3 axis, real ang) {
    real s;
    real c;
    sincos_real(ang, s, c);
    real3 k = real3(normalize(axis));
    real3 v = p - pivot;
    return pivot + v * c + cross(k, v) * s + k * (dot(k, v) * (1.0 - c));
}

real cos_real(real x) {
    real s;
    real c;
    sincos_real(x, s, c);
    return c;
}

// atan(t) for t >= 0 (Cephes' atan / atanf: range reduction, then a rational or polynomial fit). Not the
// built-in atan: llvmpipe's is off by up to 3e-6 rad, which moves skin by 1e-7 m and shows in the normals
// (the same reason TECH_NOTES gives for avoiding its acos); and GLSL has no double atan at all.
real atan_unit(real t) {
#ifdef MIEN_FP64
    double base = 0.0lf;
    double extra = 0.0lf;
    if (t > 2.41421356237309504880lf) {
        base = 1.57079632679489661923lf;
        extra = 6.123233995736765886130e-17lf;
        t = -1.0lf / t;
    } else if (t > 0.66lf) {
        base = 0.78539816339744830962lf;
        extra = 0.5lf * 6.123233995736765886130e-17lf;
        t = (t - 1.0lf) / (t + 1.0lf);
    }
    double z = t * t;
    double p = (((-8.750608600031904122785e-1lf * z - 1.615753718733365076637e1lf) * z
                 - 7.500855792314704667340e1lf) * z - 1.228866684490136173410e2lf) * z
               - 6.485021904942025371773e1lf;
    double q = ((((z + 2.485846490142306297962e1lf) * z + 1.650270098316988542046e2lf) * z
                 + 4.328810604912902668951e2lf) * z + 4.853903996359136964868e2lf) * z
               + 1.945506571482613964425e2lf;
    return base + (t * (z * p / q) + t) + extra;
#else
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
#endif
}

// atan(y / x) for y >= 0, in [0, pi].
real atan2_upper(real y, real x) {
    if (x > 0.0) {
        return atan_unit(y / x);
    }
    if (x < 0.0) {
        return real(2.0 * HALF_PI) - atan_unit(y / -x);
    }
    return real(HALF_PI);
}

// facecore.deform.muscle_field for one muscle and one rest point, per unit contraction. In real
// precision: where the deformation folds the skin (a mouth corner under extreme contractions) neighbouring
// normals cancel and float rounding of the displacement shows in the normal.
real3 muscle_field(real3 rest, int m) {
    real3 axis = u_insertion[m] - u_origin[m];
    real len = length(axis);
    real3 axis_u = axis / len;
    real3 rel = rest - u_origin[m];
    real dist = length(rel);
    real falloff_start = real(u_falloff_start[m]);
    real falloff_end = real(u_falloff_end[m]);
    real zone = real(u_zone_rad[m]);
    // Outside the falloff end the radial factor is 0: skip the trigonometry (most of the face, most muscles).
    if (dist <= 0.0 || dist >= falloff_end) {
        return real3(0.0);
    }
    real3 n = rel / dist;
    real cos_b = clamp(dot(n, axis_u), -1.0, 1.0);
    // beta from atan(|sin|, cos) as facecore does, never acos; |sin| from the cross product stays accurate
    // near beta = 0, where 1 - cos^2 cancels.
    real sin_b = length(cross(n, axis_u));
    real beta = atan2_upper(sin_b, cos_b);
    real half_pi = real(HALF_PI);
    real ang = beta < zone ? cos_real(beta / zone * half_pi) : real(0.0);
    real rad;
    if (dist < falloff_start) {
        rad = cos_real((1.0 - dist / falloff_start) * half_pi);
    } else {
        rad = cos_real((dist - falloff_start) / (falloff_end - falloff_start) * half_pi);
    }
    return n * (-len * ang * rad);
}

// facecore.deform.sphincter_field for one sphincter and one rest point, per unit contraction.
real3 sphincter_field(real3 rest, int s) {
#ifdef MIEN_FP64
    dmat3 frame = dmat3(u_sph_frame[s]);
#else
    mat3 frame = u_sph_frame[s];
#endif
    real3 q = (rest - u_sph_centre[s]) * frame;
    real a = real(u_sph_semi_axes[s].x);
    real b = real(u_sph_semi_axes[s].y);
    real e = sqrt((q.x / a) * (q.x / a) + (q.y / b) * (q.y / b));
    real depth = real(u_sph_depth[s]);
    if (!(e < 1.0 && abs(q.z) < depth)) {
        return real3(0.0);
    }
    real f = (1.0 - e) * cos_real(min(abs(q.z) / depth, real(1.0)) * real(HALF_PI));
    real squeeze = real(u_sph_squeeze[s]);
    real3 local = real3(-squeeze * f * q.x, -squeeze * f * q.y, real(u_sph_pucker[s]) * f);
    return frame * local;
}

// A secondary-motion region's weight in the current state (facecore.bulges.region_weights).
real bulge_weight(int r) {
    real w = real(0.0);
    for (int k = 0; k < BULGE_DRIVERS; ++k) {
        int i = u_bulge_control[r * BULGE_DRIVERS + k];
        if (i >= 0) {
            w += real(u_bulge_gain[r * BULGE_DRIVERS + k]) * control(i);
        }
    }
    return w;
}

// The whole of SPEC.md section 2 for one point.
//   bits.x: bit m set where muscle m can move the point (within its falloff end and zone, mask non-zero),
//   bits.y: likewise bit s for sphincter s. Both are precomputed from the rest pose by the packing; a clear
//     bit's field is exactly 0 there, so skipping it changes nothing, and the loops run only over the few
//     muscles that reach the point (a shader's branches do not skip work on SIMD hardware such as
//     llvmpipe, but a shorter loop does).
//   masks: the point's value of each rig mask slot (columns in_mask_a..d).
//   hinge_w = (jaw, lid slot 0, lid slot 1, tongue) and rigid_w = (eye slot 0, eye slot 1, head) weights,
//     each as a float pair (hi + lo = the float64 weight) so the weighted angles keep double precision.
//   bulge_ids: the (at most two) secondary-motion regions that move the point, 1 + the region's index, 0
//     for none; bulge_a, bulge_b their displacements at weight 1 (facecore.bulges.BulgeRig.slots).
int lowest_bit(uint bits) {
    // Index of the lowest set bit: log2 of a power of two is exact in float32 (GLSL 3.30 has no findLSB).
    uint low = bits & (~bits + 1u);
    return int(log2(float(low)) + 0.5);
}

real3 deform_point(real3 rest, uvec2 bits_in, mat4 masks, vec4 hinge_w, vec4 hinge_w_lo,
                   vec3 rigid_w, vec3 rigid_w_lo, uvec2 bulge_ids, vec3 bulge_a, vec3 bulge_b) {
    // 1-2. Linear part: every field from the rest position, summed (order-free, linear in c).
    real3 disp = real3(0.0);
    uint bits = bits_in.x;
    while (bits != 0u) {
        int m = lowest_bit(bits);
        bits &= bits - 1u;
        int mk = u_muscle_mask[m];
        real c = control(u_muscle_control[m]);
        if (mk < 0 || c == 0.0) {
            continue;
        }
        real w = real(mask_value(mk, masks));
        disp += c * w * muscle_field(rest, m);
    }
    bits = bits_in.y;
    while (bits != 0u) {
        int s = lowest_bit(bits);
        bits &= bits - 1u;
        int mk = u_sph_mask[s];
        real c = control(u_sph_control[s]);
        if (mk < 0 || c == 0.0) {
            continue;
        }
        real w = real(mask_value(mk, masks));
        disp += c * w * sphincter_field(rest, s);
    }
    // 2b. Secondary motion, also from the rest pose and linear in c.
    if (bulge_ids.x != 0u) {
        disp += bulge_weight(int(bulge_ids.x) - 1) * real3(bulge_a);
    }
    if (bulge_ids.y != 0u) {
        disp += bulge_weight(int(bulge_ids.y) - 1) * real3(bulge_b);
    }
    real3 p = rest + disp;

    // 3. Jaw: rotate about the hinge by weight * J1 * angle, then translate by weight * shift.
    real w_jaw = real(hinge_w.x) + real(hinge_w_lo.x);
    real3 tongue_pivot = u_tongue_pivot;
    vec3 tongue_axis = u_tongue_axis;
    if (u_has_jaw != 0) {
        real3 shift = (control(CTRL_JAW_THRUST) * real3(u_jaw_thrust_axis)
                       + control(CTRL_JAW_SLIDE) * real3(u_jaw_slide_axis)) * real(u_mouth_width);
        real full = control(CTRL_JAW_OPEN) * real(u_jaw_angle_rad);
        p = rotate_about(p, u_jaw_pivot, u_jaw_axis, w_jaw * full);
        p += w_jaw * shift;
        // The tongue rides on the jaw: its root and axis move like a fully weighted jaw vertex.
        tongue_pivot = rotate_about(u_tongue_pivot, u_jaw_pivot, u_jaw_axis, full) + shift;
        tongue_axis = vec3(rotate_about(real3(u_tongue_axis), real3(0.0), u_jaw_axis, full));
    }
    // 4. Eyelids: closure times the rest opening angle, in the rig's order.
    for (int k = 0; k < 2; ++k) {
        if (u_lid_control[k] < 0) {
            continue;
        }
        real w = k == 0 ? real(hinge_w.y) + real(hinge_w_lo.y) : real(hinge_w.z) + real(hinge_w_lo.z);
        real theta = control(u_lid_control[k]) * real(u_lid_angle_rad[k]);
        p = rotate_about(p, u_lid_pivot[k], u_lid_axis[k], w * theta);
    }
    // 5. Eyeballs: pitch, then yaw about the fixed vertical axis, each scaled by the eye weight.
    for (int k = 0; k < 2; ++k) {
        if (u_eye_pitch_control[k] < 0) {
            continue;
        }
        real w = k == 0 ? real(rigid_w.x) + real(rigid_w_lo.x) : real(rigid_w.y) + real(rigid_w_lo.y);
        real pitch = control(u_eye_pitch_control[k]) * DEG;
        real yaw = control(u_eye_yaw_control[k]) * DEG;
        p = rotate_about(p, u_eye_centre[k], u_eye_pitch_axis[k], w * pitch);
        p = rotate_about(p, u_eye_centre[k], u_eye_yaw_axis[k], w * yaw);
    }
    // 6. Tongue: the tip turns up about the (jaw-carried) root.
    if (u_has_tongue != 0) {
        real w = real(hinge_w.w) + real(hinge_w_lo.w);
        real theta = control(CTRL_TONGUE_RAISE) * real(u_tongue_angle_rad);
        p = rotate_about(p, tongue_pivot, tongue_axis, w * theta);
    }
    // 7. Head: R_y(yaw) R_x(pitch) R_z(roll) about FDP 7.1, i.e. roll first, each angle times the weight.
    if (u_has_head != 0) {
        real w = real(rigid_w.z) + real(rigid_w_lo.z);
        p = rotate_about(p, u_head_pivot, u_head_frame[2], w * (control(CTRL_HEAD_ROLL) * DEG));
        p = rotate_about(p, u_head_pivot, u_head_frame[0], w * (control(CTRL_HEAD_PITCH) * DEG));
        p = rotate_about(p, u_head_pivot, u_head_frame[1], w * (control(CTRL_HEAD_YAW) * DEG));
    }
    return p;
}
