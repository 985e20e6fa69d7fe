// Normal pass: the area-weighted unit normal of the DEFORMED surface at each vertex, as
// facecore.deform.vertex_normals computes it, captured by transform feedback into the normal buffer.
//
// Positions are the deformation pass's float pairs (hi + lo), this vertex's from the position buffer as
// attributes, its neighbours' from the same buffer read as a storage buffer (MIEN_SSBO, GL 4.3: plain
// loads, twice as fast as texel fetches on llvmpipe), or else from u_positions (two RGB32F texels per
// vertex, hi then lo, copied on the GPU from the buffer). Edges are (hi_b - hi_a) + (lo_b - lo_a): neighbouring hi values subtract exactly
// in float, so the edges keep the pair's precision, which the sharp ridges of the teeth need.
//
// The ring (the Ring storage buffer, or u_corners with two entries per texel) holds each vertex's
// one-ring as fans in winding order (see app/render/renderer.py:fan_lists): consecutive entries (a, b)
// are one triangle's other two corners, so (a - p) x (b - p) is its normal scaled by twice its area; -1
// starts a new fan.
#ifdef MIEN_SSBO
layout(std430, binding = 0) readonly buffer Positions { float pos[]; };
layout(std430, binding = 1) readonly buffer Ring { int ring[]; };
#else
uniform sampler2D u_positions;
uniform isampler2D u_corners;
#endif

in ivec2 in_adjacency;  // (first ring entry, number of entries)
in vec3 in_hi;
in vec3 in_lo;

out vec3 v_normal;
out float v_crease;  // > 0 where the surface is concave (a fold, a furrow): the shading darkens it

#ifdef MIEN_SSBO
vec3 edge_to(int id) {
    vec3 hi = vec3(pos[6 * id], pos[6 * id + 1], pos[6 * id + 2]);
    vec3 lo = vec3(pos[6 * id + 3], pos[6 * id + 4], pos[6 * id + 5]);
    return (hi - in_hi) + (lo - in_lo);
}

int ring_entry(int e) {
    return ring[e];
}
#else
ivec2 texel(int i, int width) {
    return ivec2(i % width, i / width);
}

vec3 edge_to(int id) {
    int pw = textureSize(u_positions, 0).x;
    vec3 hi = texelFetch(u_positions, texel(2 * id, pw), 0).xyz;
    vec3 lo = texelFetch(u_positions, texel(2 * id + 1, pw), 0).xyz;
    return (hi - in_hi) + (lo - in_lo);
}

int ring_entry(int e) {
    ivec2 two = texelFetch(u_corners, texel(e / 2, textureSize(u_corners, 0).x), 0).xy;
    return e % 2 == 0 ? two.x : two.y;
}
#endif

void main() {
    vec3 n = vec3(0.0);
    vec3 to_ring = vec3(0.0);  // sum of edges to the one-ring: the umbrella Laplacian, for v_crease
    float ring_len = 0.0;
    vec3 prev = vec3(0.0);
    bool have_prev = false;
    for (int k = 0; k < in_adjacency.y; ++k) {
        int id = ring_entry(in_adjacency.x + k);
        if (id < 0) {
            have_prev = false;
            continue;
        }
        vec3 edge = edge_to(id);
        if (have_prev) {
            n += cross(prev, edge);
            to_ring += edge;
            ring_len += length(edge);
        }
        prev = edge;
        have_prev = true;
    }
    float len = length(n);
    v_normal = len > 0.0 ? n / len : vec3(0.0);
    // How far the ring's centre lies above the tangent plane, per unit edge length: a scale-free measure
    // of concavity (about 0 on smooth skin, positive in creases, negative on ridges).
    v_crease = (len > 0.0 && ring_len > 0.0) ? dot(to_ring, v_normal) / ring_len : 0.0;
}
