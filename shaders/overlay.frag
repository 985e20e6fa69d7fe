in vec4 v_color;
uniform int u_round;  // 1: points are drawn as discs
layout(location = 0) out vec4 f_color;

void main() {
    if (u_round == 1) {
        vec2 d = gl_PointCoord * 2.0 - 1.0;
        float r2 = dot(d, d);
        if (r2 > 1.0) {
            discard;
        }
        // A dark outline keeps points legible on light and dark skin alike.
        f_color = r2 > 0.55 ? vec4(0.05, 0.05, 0.05, v_color.a) : v_color;
        return;
    }
    f_color = v_color;
}
