in vec2 v_uv;
uniform vec3 u_top;
uniform vec3 u_bottom;
layout(location = 0) out vec4 f_color;
void main() {
    float t = clamp(v_uv.y, 0.0, 1.0);
    // A little radial light behind the head keeps the silhouette readable.
    float glow = 1.0 - smoothstep(0.0, 0.8, length((v_uv - vec2(0.5, 0.55)) * vec2(1.0, 1.3)));
    vec3 c = mix(u_bottom, u_top, t) + 0.06 * glow;
    f_color = vec4(c, 1.0);
}
