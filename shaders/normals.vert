// Normal pass: the area-weighted unit normal of the DEFORMED surface at each vertex, as
// facecore.deform.vertex_normals computes it, captured by transform feedback into the normal buffer.
//
// u_positions holds the deformed positions as the deformation pass wrote them, two RGB32F texels per
// vertex (hi, lo: position = hi + lo), in rows of textureSize().x texels (copied on the GPU from the
// position buffer). Edges are taken as (hi_b - hi_a) + (lo_b - lo_a): the hi difference of neighbours is
// exact in float, so edges keep the pair's precision. u_corners holds, for every (vertex, incident
// triangle) pair in a CSR list, the triangle's other two vertices in winding order, so (b - p) x (c - p)
// is the triangle's normal scaled by twice its area, whichever corner p is.
uniform sampler2D u_positions;
uniform isampler2D u_corners;

in ivec2 in_adjacency;  // (first entry in u_corners, number of incident triangles)

out vec3 v_normal;
out float v_crease;  // > 0 where the surface is concave (a fold, a furrow): the shading darkens it

ivec2 texel(int i, int width) {
    return ivec2(i % width, i / width);
}

vec3 fetch(int t, int width) {
    return texelFetch(u_positions, texel(t, width), 0).xyz;
}

void main() {
    int pw = textureSize(u_positions, 0).x;
    int cw = textureSize(u_corners, 0).x;
    int v = gl_VertexID;
    vec3 hi = fetch(2 * v, pw);
    vec3 lo = fetch(2 * v + 1, pw);
    vec3 n = vec3(0.0);
    vec3 to_ring = vec3(0.0);  // sum of edges to the one-ring: the umbrella Laplacian, for v_crease
    float ring_len = 0.0;
    for (int k = 0; k < in_adjacency.y; ++k) {
        ivec2 bc = texelFetch(u_corners, texel(in_adjacency.x + k, cw), 0).xy;
        vec3 eb = (fetch(2 * bc.x, pw) - hi) + (fetch(2 * bc.x + 1, pw) - lo);
        vec3 ec = (fetch(2 * bc.y, pw) - hi) + (fetch(2 * bc.y + 1, pw) - lo);
        n += cross(eb, ec);
        to_ring += eb + ec;
        ring_len += length(eb) + length(ec);
    }
    float len = length(n);
    v_normal = len > 0.0 ? n / len : vec3(0.0);
    // How far the ring's centre lies above the tangent plane, per unit edge length: a scale-free measure
    // of concavity (about 0 on smooth skin, positive in creases, negative on ridges).
    v_crease = (len > 0.0 && ring_len > 0.0) ? dot(to_ring, v_normal) / ring_len : 0.0;
}
