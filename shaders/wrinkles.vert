// Wrinkle pass: each vertex's wrinkle amplitude per slot for the current face state, captured by transform
// feedback into the wrinkle buffer the drawing pass reads (facecore/wrinkles.py is the reference, held to
// this by tests/test_wrinkles.py). Runs once per change of the state, after the deformation.
//
// A region's weight is clamp(sum of gain * clamp(control), 0, 1) over its drivers; a slot's amplitude is
// the sum over its regions of the vertex's region mask times the region's weight.
const int MAX_REGIONS = 16;   // facecore.wrinkles.MAX_REGIONS
const int N_SLOTS = 4;        // facecore.wrinkles.N_SLOTS

uniform float u_wcontrols[N_CONTROLS];  // the raw face state (clamped here, as facecore clamps it)
uniform float u_wlo[N_CONTROLS];
uniform float u_whi[N_CONTROLS];
uniform ivec4 u_region_control[MAX_REGIONS];  // control index of each driver, -1: none
uniform vec4 u_region_gain[MAX_REGIONS];
uniform int u_region_slot[MAX_REGIONS];        // -1: no region in this entry

in vec4 in_wmask_a;  // region masks 0-3
in vec4 in_wmask_b;  // 4-7
in vec4 in_wmask_c;  // 8-11
in vec4 in_wmask_d;  // 12-15

out vec4 v_wrinkle;

float control(int i) {
    return clamp(u_wcontrols[i], u_wlo[i], u_whi[i]);
}

void main() {
    mat4 masks = mat4(in_wmask_a, in_wmask_b, in_wmask_c, in_wmask_d);
    vec4 amp = vec4(0.0);
    for (int r = 0; r < MAX_REGIONS; ++r) {
        int slot = u_region_slot[r];
        if (slot < 0) {
            continue;
        }
        float m = masks[r / 4][r % 4];
        if (m == 0.0) {
            continue;  // most vertices lie in no region: skip the drivers
        }
        float w = 0.0;
        for (int k = 0; k < 4; ++k) {
            int c = u_region_control[r][k];
            if (c >= 0) {
                w += u_region_gain[r][k] * control(c);
            }
        }
        amp[slot] += m * clamp(w, 0.0, 1.0);
    }
    v_wrinkle = amp;
}
