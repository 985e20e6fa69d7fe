// Shading an animator can judge an expression by: soft skin (wrapped, red-shifted diffuse, a faint sheen),
// eyes with sclera, iris, limbus and pupil drawn from the eyeball's rest coordinates (so they turn with the
// eye), glossy teeth, a wet tongue and a mouth that darkens with depth behind the lips.
//
// Materials come per part label (facecore.face.PARTS, extended by the head): u_part_kind picks the model,
// u_part_color the albedo. Lighting is in view space: a key light above and to the camera's left, a fill
// from the right, a rim from behind, and a sky/ground ambient.

const int KIND_SKIN = 0;
const int KIND_EYE = 1;
const int KIND_TEETH = 2;
const int KIND_CAVITY = 3;
const int KIND_WET = 4;
const int KIND_HAIR = 5;
const int MAX_PARTS = 32;

uniform int u_part_kind[MAX_PARTS];
uniform vec3 u_eye_centre_rest[2];
uniform vec3 u_eye_forward[2];      // rest gaze direction of each eye slot
uniform vec2 u_iris_pupil;          // angular radii (radians, from the gaze axis) of the iris and pupil
uniform vec3 u_mouth_front;         // a rest point between the lips: how deep inside the mouth a point is
uniform float u_mouth_depth;        // metres behind the lips over which the mouth falls into shadow
uniform vec2 u_crease_gain;         // (how much the deepest creases darken, crease value for full effect)
uniform int u_mode;                 // 0 shaded, 1 flat wire colour
// MIEN_LEAN, the variant for the triangles without an eye or hair corner (app/render/materials.py
// lean_first puts them first in each range): it leaves out the eyes' and the hair's code, which llvmpipe
// runs, masked, for every fragment it shades (about 40 % of each skin fragment's time).
// Wrinkles (facecore/wrinkles.py), in the MIEN_WRINKLES variant, which the renderer draws only while a
// wrinkle region is active (the code costs llvmpipe ~40 % of a frame even where no pixel is wrinkled): a
// height field per slot, h(s, t) <= 0 times the slot's amplitude, bends the normal (bump mapping without
// tangents: the surface gradient from screen-space derivatives, Mikkelsen 2010, "Bump Mapping
// Unparametrized Surfaces on the GPU") and darkens the grooves a little.
const int N_WRINKLE_SLOTS = 4;
uniform vec4 u_wrinkle_shape[N_WRINKLE_SLOTS];     // (depth at amplitude 1 [m], groove half-width in s,
                                                   //  variation along a line, 1: dimples instead of lines)
// A face's own materials (from its MTL / glTF): linear base colour and opacity, and the layer of its
// base-colour texture in u_textures (-1: none). Used where v_mat >= 0 (the draw vertices of a face with a
// surface); everything else keeps the part's look.
const int MAX_MATERIALS = 32;
uniform vec4 u_mat_color[MAX_MATERIALS];
uniform int u_mat_tex[MAX_MATERIALS];
uniform sampler2DArray u_textures;
uniform int u_prim_offset;          // first triangle of this draw call (the index buffer's ranges: plain, wrinkled, transparent)
// A partial redraw (app/render/partial.py) draws a subset of the triangles from an index buffer of its own:
// then (u_prim_lookup = 1) a triangle's id is its place in the whole draw order, read from u_prim_ids.
uniform int u_prim_lookup;
uniform isampler2D u_prim_ids;
const int PRIM_WIDTH = 4096;        // app/render/topology.py TEXTURE_WIDTH
uniform vec4 u_wire_color;
uniform vec3 u_key_dir;             // the key light's direction in view space (FaceRenderer.key_light)
uniform float u_key_gain;           // and its strength (1: the studio's look)
uniform mat4 u_view;                // the vertex stage's view matrix: hair strands run along rest-space flow

in vec3 v_world;
in vec3 v_normal_view;
in vec3 v_pos_view;
in vec3 v_rest;
in vec3 v_albedo;
in float v_crease;
#ifdef MIEN_WRINKLES
in vec4 v_wrinkle;   // amplitude per slot, from the wrinkle pass
in vec4 v_wphase_a;  // (s, t) of slots 0 and 1
in vec4 v_wphase_b;  // (s, t) of slots 2 and 3
#endif
in vec2 v_uv;
flat in int v_label;
flat in int v_eye;
flat in int v_mat;

layout(location = 0) out vec4 f_color;
layout(location = 1) out int f_id;        // triangle + 1 (0 = background), for picking
layout(location = 2) out vec4 f_world;    // deformed world position, w = 1 on the mesh

vec3 to_srgb(vec3 c) {
    return pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2));
}

vec3 srgb(vec3 c) {
    return pow(c, vec3(2.2));
}

// Iris / pupil pattern on an eyeball: t = angle from the gaze axis (radians), phi = angle around it.
vec3 eye_albedo(vec3 dir, vec3 fwd) {
    float c = clamp(dot(dir, fwd), -1.0, 1.0);
    vec3 side = normalize(abs(fwd.y) < 0.9 ? cross(fwd, vec3(0.0, 1.0, 0.0)) : cross(fwd, vec3(1.0, 0.0, 0.0)));
    vec3 upv = cross(side, fwd);
    vec3 t3 = dir - fwd * c;
    float t = atan(length(t3), c);
    float phi = atan(dot(t3, upv), dot(t3, side));
    float IRIS = u_iris_pupil.x;   // ~31 degrees: a 12 mm iris on a 23 mm eyeball
    float PUPIL = u_iris_pupil.y;
    vec3 sclera = srgb(vec3(0.93, 0.91, 0.88));
    // The sclera reddens slightly toward the corners (away from the iris).
    sclera = mix(sclera, srgb(vec3(0.90, 0.80, 0.78)), smoothstep(0.9, 1.6, t));
    float streak = 0.5 + 0.5 * sin(phi * 37.0) * sin(phi * 13.0 + t * 40.0);
    vec3 iris = mix(srgb(vec3(0.22, 0.34, 0.42)), srgb(vec3(0.42, 0.52, 0.50)), streak * smoothstep(PUPIL, IRIS, t));
    iris = mix(iris, srgb(vec3(0.45, 0.33, 0.18)), smoothstep(PUPIL + 0.08, PUPIL, t) * 0.6);  // warm collarette
    iris *= mix(1.0, 0.35, smoothstep(IRIS - 0.10, IRIS, t));  // dark limbal ring
    vec3 col = mix(iris, sclera, smoothstep(IRIS - 0.01, IRIS + 0.015, t));
    col = mix(vec3(0.01), col, smoothstep(PUPIL - 0.015, PUPIL + 0.01, t));
    return col;
}

const float TAU = 6.2831853;

// Hair (the scalp's cap, brows, lashes): strands run along a flow direction on the rest mesh, so the
// highlight is a band across the strands (Kajiya and Kay 1989: specular from the angle between the half
// vector and the strand, not the normal) and the colour varies across them in fine streaks and coarser
// clumps. Short hair falls away from the crown (every strand a ray from a point under it, so a strand is a
// direction from there and the streaks are a function of that direction's azimuth); brows run out from the
// nose. In rest space (metres).
const vec3 HAIR_CROWN = vec3(0.0, 0.065, -0.035);

float brow_weight(vec3 rest) {
    return smoothstep(0.05, 0.035, rest.y) * step(0.05, rest.z);
}

vec3 hair_flow(vec3 rest) {
    vec3 fall = normalize(rest - HAIR_CROWN);
    vec3 brow = normalize(vec3(sign(rest.x), 0.12, -0.25));
    return normalize(mix(fall, brow, brow_weight(rest)));
}

float hair_streaks(vec3 rest) {
    vec3 d = rest - HAIR_CROWN;
    float r = length(d.xz);
    float az = atan(d.x, d.z);
    float el = atan(d.y, r);
    // Azimuth: ~1 mm streaks and ~4 mm clumps where the hair is 7 cm from the axis, wavering with elevation.
    float fine = sin(440.0 * az + 9.0 * sin(7.0 * el + 2.0 * az)) * sin(170.0 * az + 23.0 * el);
    float clump = sin(110.0 * az + 3.0 * sin(5.0 * el + 1.3)) * (0.6 + 0.4 * sin(37.0 * az - 11.0 * el));
    float scalp = 0.5 + 0.5 * (0.35 * fine + 0.65 * clump);
    float across = rest.y - 0.25 * abs(rest.x);  // brows: streaks along the brow
    float brow = 0.5 + 0.25 * sin(TAU * across / 0.0009 + 4.0 * sin(TAU * abs(rest.x) / 0.006))
                     * sin(TAU * abs(rest.x) / 0.0023 + 1.3);
    // The streaks crowd toward the crown's axis: fade them out there.
    return mix(mix(0.5, scalp, smoothstep(0.015, 0.04, r)), brow, brow_weight(rest));
}

// The chin's dimples: two skewed, warped grids of soft bumps, irregular enough to read as dimpled skin
// (no visible rows), smooth enough to stay bumps rather than pits. In [-0.4, 0].
float dimple_height(vec2 st) {
    vec2 w = st + 0.12 * vec2(sin(TAU * 0.43 * st.y + 0.7), sin(TAU * 0.37 * st.x + 1.9));
    float n = sin(TAU * w.x) * sin(TAU * w.y)
            + 0.7 * sin(TAU * (0.62 * w.x + 0.79 * w.y) + 1.1) * sin(TAU * (0.79 * w.x - 0.62 * w.y) + 0.4);
    return -0.4 * smoothstep(-0.9, 1.5, n);
}

// A slot's height field at pattern coordinates st and its partial derivatives: (h, dh/ds, dh/dt), h in
// [-1, 0]. Lines: a Gaussian groove where s is an integer, its depth wandering along t with a different
// wander per line, so lines break up instead of reading as stripes; derivatives in closed form (one exp
// and four sines per slot: llvmpipe runs this for every wrinkled pixel). Dimples: forward differences.
vec3 wrinkle_field(vec4 shape, vec2 st) {
    if (shape.w > 0.5) {
        const float E = 0.02;
        float h = dimple_height(st);
        return vec3(h, (dimple_height(st + vec2(E, 0.0)) - h) / E, (dimple_height(st + vec2(0.0, E)) - h) / E);
    }
    const float A1 = TAU * 0.23;
    const float A2 = TAU * 0.11;
    float sigma = max(shape.y, 1e-3);
    float k = floor(st.x + 0.5);
    float d = (st.x - k) / sigma;
    float g = exp(-d * d);
    float p1 = A1 * st.y + 2.4 * k;
    float p2 = A2 * st.y + 1.7 * k;
    float along = 0.5 + 0.5 * sin(p1) * cos(p2);
    float d_along = 0.5 * (A1 * cos(p1) * cos(p2) - A2 * sin(p1) * sin(p2));
    float depth = 1.0 - shape.z + shape.z * along;
    return vec3(-g * depth, 2.0 * g * depth * d / sigma, -g * shape.z * d_along);
}

void main() {
    int prim = gl_PrimitiveID + u_prim_offset;
    f_id = (u_prim_lookup != 0 ? texelFetch(u_prim_ids, ivec2(prim % PRIM_WIDTH, prim / PRIM_WIDTH), 0).r : prim) + 1;
    f_world = vec4(v_world, 1.0);
    if (u_mode == 1) {
        f_color = u_wire_color;
        return;
    }
    int kind = u_part_kind[v_label];
    vec3 albedo = v_albedo;

    vec3 n = normalize(v_normal_view);
    if (!gl_FrontFacing) {
        n = -n;  // inner walls of the mouth and lids seen from inside
    }
    vec3 v = normalize(-v_pos_view);

    float wrinkle_shadow = 1.0;
#ifdef MIEN_WRINKLES
    // Derivatives outside any branch (they are undefined in non-uniform control flow).
    vec3 dpdx = dFdx(v_pos_view);
    vec3 dpdy = dFdy(v_pos_view);
    vec4 dax = dFdx(v_wphase_a), day = dFdy(v_wphase_a);
    vec4 dbx = dFdx(v_wphase_b), dby = dFdy(v_wphase_b);
    if (any(greaterThan(v_wrinkle, vec4(0.0)))) {
        vec3 r1 = cross(dpdy, n);
        vec3 r2 = cross(n, dpdx);
        float det = dot(dpdx, r1);
        if (abs(det) > 0.0) {
            vec3 grad = vec3(0.0);
            float depth_sum = 0.0;
            for (int k = 0; k < N_WRINKLE_SLOTS; ++k) {
                float amp = v_wrinkle[k];
                if (amp <= 0.0) {
                    continue;
                }
                vec2 st = k == 0 ? v_wphase_a.xy : k == 1 ? v_wphase_a.zw : k == 2 ? v_wphase_b.xy : v_wphase_b.zw;
                vec2 sx = k == 0 ? dax.xy : k == 1 ? dax.zw : k == 2 ? dbx.xy : dbx.zw;
                vec2 sy = k == 0 ? day.xy : k == 1 ? day.zw : k == 2 ? dby.xy : dby.zw;
                vec4 shape = u_wrinkle_shape[k];
                vec3 f = wrinkle_field(shape, st);
                // Surface gradients of s and t (per metre), then the chain rule through h.
                vec3 gs = (sx.x * r1 + sy.x * r2) / det;
                vec3 gt = (sx.y * r1 + sy.y * r2) / det;
                grad += shape.x * amp * (f.y * gs + f.z * gt);
                depth_sum += amp * -f.x;
            }
            n = normalize(n - grad);
            wrinkle_shadow = 1.0 - 0.3 * clamp(depth_sum, 0.0, 1.0);
        }
    }
#endif

    float alpha = 1.0;
    if (v_mat >= 0) {
        int m = min(v_mat, MAX_MATERIALS - 1);
        albedo = u_mat_color[m].rgb;
        alpha = u_mat_color[m].a;
        if (u_mat_tex[m] >= 0) {
            vec4 t = texture(u_textures, vec3(v_uv, float(u_mat_tex[m])));
            albedo = srgb(t.rgb);
            alpha *= t.a;
        }
    }
#ifndef MIEN_LEAN
    else if (kind == KIND_EYE && v_eye >= 0) {
        albedo = eye_albedo(normalize(v_rest - u_eye_centre_rest[v_eye]), normalize(u_eye_forward[v_eye]));
    }
#endif

    vec3 key_dir = normalize(u_key_dir);
    vec3 fill_dir = normalize(vec3(0.75, -0.05, 0.45));
    vec3 rim_dir = normalize(vec3(0.30, 0.40, -0.85));
    vec3 key_col = vec3(1.00, 0.95, 0.88) * 1.55 * u_key_gain;
    vec3 fill_col = vec3(0.55, 0.62, 0.75) * 0.35;
    vec3 rim_col = vec3(0.9, 0.9, 1.0) * 0.5;

    // Wrapped diffuse, wider in red: light bleeding under the skin softens the terminator.
    vec3 wrap = kind == KIND_SKIN ? vec3(0.45, 0.25, 0.20) : (kind == KIND_WET ? vec3(0.3) : vec3(0.05));
    vec3 nk = vec3(dot(n, key_dir));
    vec3 diff_key = clamp((nk + wrap) / (1.0 + wrap), 0.0, 1.0);
    vec3 diff_fill = clamp((vec3(dot(n, fill_dir)) + wrap) / (1.0 + wrap), 0.0, 1.0);
    float sky = 0.5 + 0.5 * n.y;
    vec3 ambient = mix(vec3(0.06, 0.05, 0.045), vec3(0.17, 0.18, 0.21), sky);

    // Creases (nasolabial fold, brow furrows, lid folds) darken: a cheap occlusion that follows the
    // deformation, so a contracting muscle's folds show.
    float cavity = (1.0 - u_crease_gain.x * smoothstep(0.0, u_crease_gain.y, v_crease)) * wrinkle_shadow;
    // Ambient occlusion of the mouth interior, from depth behind the lips.
    if (kind == KIND_CAVITY || kind == KIND_TEETH || kind == KIND_WET) {
        float depth = max(u_mouth_front.z - v_rest.z, 0.0);
        // Teeth catch light from the opening and stay readable; the cavity walls fall into shadow.
        float floor_ = kind == KIND_TEETH ? 0.45 : 0.18;
        cavity *= mix(floor_, 1.0, exp(-depth / max(u_mouth_depth, 1e-4)));
        ambient = mix(ambient, vec3(0.10, 0.06, 0.05), 0.5);  // light inside the mouth is warm
    }

    // Skin: two soft lobes, a broad sheen (the skin's oily film, rough) and a narrower, fainter one, both
    // Fresnel-weighted so they grow at grazing angles and never read as plastic. Teeth, gums and tongue are
    // wet: a tight, bright highlight over a broad one (saliva over the tissue).
    float shininess = 14.0;
    float spec_amt = 0.07;
    float shininess2 = 70.0;
    float spec_amt2 = 0.05;
    if (kind == KIND_EYE) { shininess = 400.0; spec_amt = 1.2; spec_amt2 = 0.0; }
    else if (kind == KIND_TEETH) { shininess = 60.0; spec_amt = 0.30; shininess2 = 300.0; spec_amt2 = 0.55; }
    else if (kind == KIND_WET) { shininess = 40.0; spec_amt = 0.20; shininess2 = 260.0; spec_amt2 = 0.80; }
    else if (kind == KIND_HAIR) { shininess = 10.0; spec_amt = 0.0; spec_amt2 = 0.0; }
    else if (kind == KIND_CAVITY) { shininess = 40.0; spec_amt = 0.1; spec_amt2 = 0.0; }
    vec3 h = normalize(key_dir + v);
    float fres = 0.04 + 0.96 * pow(1.0 - max(dot(n, v), 0.0), 5.0);
    float ndh = max(dot(n, h), 0.0);
    float spec = (spec_amt * pow(ndh, shininess) + spec_amt2 * pow(ndh, shininess2)) * (0.25 + fres)
               * smoothstep(-0.05, 0.15, dot(n, key_dir));
    float rim = pow(clamp(1.0 - max(dot(n, v), 0.0), 0.0, 1.0), 3.0) * max(dot(n, rim_dir) + 0.4, 0.0);

    vec3 hair_spec = vec3(0.0);
#ifndef MIEN_LEAN
    if (kind == KIND_HAIR && v_mat < 0) {
        // The strand tangent, from the flow on the rest mesh (the view is a rigid motion; the head's own turn
        // is small next to the strands' spread, so rest space stands in for world space).
        vec3 n_rest = transpose(mat3(u_view)) * n;
        vec3 flow = hair_flow(v_rest);
        vec3 t_rest = normalize(flow - n_rest * dot(n_rest, flow) + vec3(1e-5));
        float streak = hair_streaks(v_rest);
        albedo *= mix(0.75, 1.2, streak);
        vec3 t = normalize(mat3(u_view) * t_rest);
        float th = dot(t, h);
        // A faint white primary band, and a broader one tinted by the hair and shifted toward the root.
        // Lashes are too dark and thin to show a sheen at any framing: the bands fade out on dark hair.
        float th2 = dot(normalize(t + 0.25 * n), h);
        float lit = smoothstep(-0.1, 0.3, dot(n, key_dir)) * smoothstep(0.008, 0.035, dot(albedo, vec3(0.33)));
        hair_spec = lit * (vec3(0.035 * pow(sqrt(max(1.0 - th * th, 0.0)), 80.0) * (0.5 + streak))
                           + 0.10 * pow(sqrt(max(1.0 - th2 * th2, 0.0)), 20.0) * sqrt(albedo));
    }
#endif

    vec3 col = albedo * (diff_key * key_col + diff_fill * fill_col + ambient) * cavity;
    col += (spec + hair_spec) * key_col * cavity;
    if (kind == KIND_SKIN) {
        col += rim * rim_col * albedo * 0.8;
    }
    col = col / (1.0 + 0.35 * col);  // gentle highlight roll-off instead of clipping
    f_color = vec4(to_srgb(col), alpha);
}
