// Normal pass: the area-weighted unit normal of the DEFORMED surface at each vertex, as
// facecore.deform.vertex_normals computes it, captured by transform feedback into the normal buffer.
//
// u_positions holds the deformed positions (copied on the GPU from the position buffer), one RGB32F texel
// per vertex in rows of textureSize().x. u_corners holds, for every (vertex, incident triangle) pair in a
// CSR list, the triangle's other two vertices in winding order, so (b - p) x (c - p) is the triangle's
// normal scaled by twice its area, whichever corner p is.
uniform sampler2D u_positions;
uniform isampler2D u_corners;

in ivec2 in_adjacency;  // (first entry in u_corners, number of incident triangles)

out vec3 v_normal;

ivec2 texel(int i, int width) {
    return ivec2(i % width, i / width);
}

vec3 position(int i, int width) {
    return texelFetch(u_positions, texel(i, width), 0).xyz;
}

void main() {
    int pw = textureSize(u_positions, 0).x;
    int cw = textureSize(u_corners, 0).x;
    vec3 p = position(gl_VertexID, pw);
    vec3 n = vec3(0.0);
    for (int k = 0; k < in_adjacency.y; ++k) {
        ivec2 bc = texelFetch(u_corners, texel(in_adjacency.x + k, cw), 0).xy;
        n += cross(position(bc.x, pw) - p, position(bc.y, pw) - p);
    }
    float len = length(n);
    v_normal = len > 0.0 ? n / len : vec3(0.0);
}
