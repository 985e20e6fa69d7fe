"""Remake the screenshots of ``docs/guide.md`` by driving the real studio with imgui's test engine.

    xvfb-run -a -s "-screen 0 1600x1000x24" python -m app.studio.guide docs/

Every picture is the studio window after the steps the guide describes (the same clicks, drags and keys
an animator makes), on the built-in head, with the user's folders redirected to a temporary folder so
the guide's units never land in the real library. The last picture comes from ``mien render`` of the unit
the guide saves.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

SIZE = (1600, 1000)


def make(out_dir: Path) -> list[Path]:
    from imgui_bundle import imgui
    from imgui_bundle.immapp import testing

    from . import app as studio

    out_dir.mkdir(parents=True, exist_ok=True)
    made: list[Path] = []
    st = studio.make_state(None, screenshot_mode=True)
    unit_path: dict[str, Path] = {}

    def shot(ctx: Any, name: str) -> None:
        p = out_dir / name
        ctx.yield_(3)
        testing.capture(ctx, str(p))
        made.append(p)

    def test(ctx: Any) -> None:
        ctx.yield_(30)
        # 1. Slide muscles: mirror on, both mouth corners and the outer brows up.
        ctx.item_click("//Controls/Mirror##mirror")
        ctx.item_input_value("//Controls/zygomatic_major_l", 0.24)
        ctx.item_input_value("//Controls/frontalis_outer_l", 0.12)
        ctx.item_input_value("//Controls/frontalis_inner_l", 0.08)
        ctx.item_click("//Viewport/###view_three_quarter")
        shot(ctx, "guide_1_slide.png")
        # 2. Key them: rest at 0 s, the smile at 1 s, a muscle-profile ease between.
        ctx.item_click("//Viewport/###view_front")
        ctx.item_click("//Timeline/Key pose##key_pose")  # keys the smile at 0 s
        ctx.item_input_value("//Timeline/s##time", 1.0)
        ctx.key_press(imgui.Key.k)  # the same pose keyed at 1 s
        ctx.item_input_value("//Timeline/s##time", 0.0)
        ctx.item_click("//Controls/Reset group##reset_group_FM")
        ctx.key_press(imgui.Key.k)  # rest replaces the keys at 0 s
        ctx.item_click("//Timeline/##key_zygomatic_major_l_0")  # click one key, Ctrl+A selects them all
        ctx.key_press(imgui.Key.mod_ctrl | imgui.Key.a)
        ctx.set_ref("//Timeline")
        ctx.combo_click("##interp/muscle")
        ctx.set_ref("")
        ctx.item_input_value("//Timeline/s##time", 0.4)
        shot(ctx, "guide_2_keys.png")
        ctx.window_focus("//Curves")
        shot(ctx, "guide_3_curves.png")
        # 3. Teach: at 2 s, drag the left mouth corner (8.3) and the right (8.4) up and out; record keys.
        ctx.window_focus("//Timeline")
        ctx.item_input_value("//Timeline/s##time", 2.0)
        ctx.window_focus("//Teach")
        ctx.item_click("//Viewport/Teach")
        ctx.yield_(3)
        ctx.item_drag_with_delta("//Viewport/##fdp_8.3", imgui.ImVec2(8, -14))
        ctx.set_ref("//Teach")
        ctx.combo_click("Point##teach_point/8.4")
        ctx.set_ref("")
        ctx.item_drag_with_delta("//Viewport/##fdp_8.4", imgui.ImVec2(-8, -14))
        ctx.item_click("//Teach/Record keys##teach_record")
        shot(ctx, "guide_4_teach.png")
        ctx.item_click("//Viewport/Teach")
        # 4. Save the motion as a unit.
        ctx.window_focus("//Library")
        ctx.item_input_value("//Library/##unit_name", "my_smile")
        ctx.item_click("//Library/Save as unit##save_unit")
        ctx.yield_(6)  # its thumbnail renders
        ctx.scroll_to_bottom("//Library")
        shot(ctx, "guide_5_unit.png")
        lib = st.library
        assert lib is not None  # the Library panel made it when it was shown
        e = next(x for x in lib.entries if x.source == "user")
        unit_path["my_smile"] = e.path
        # 5. Blend units on the timeline: a new document, happy on track 0, vowel O on track 1 later.
        ctx.key_press(imgui.Key.mod_ctrl | imgui.Key.n)
        ctx.yield_(2)
        ctx.item_click("//###mien_popup/Discard##popup_discard")
        ctx.scroll_to_top("//Library")
        ctx.yield_(2)
        ctx.item_drag_and_drop("//Library/##unit_preset_happy", "//Timeline/##track_0")
        ctx.yield_(2)
        ctx.item_drag_and_drop("//Library/##unit_preset_vowel_o", "//Timeline/##track_1")
        ctx.yield_(2)
        clips = st.doc.clips
        if len(clips) == 2:
            st.doc.run("clip.set", uid=clips[0].uid, start=0.0, hold=1.0)
            st.doc.run("clip.set", uid=clips[1].uid, start=0.8, intensity=0.8, hold=0.6)
            st.selected_clip = clips[1].uid
        ctx.item_input_value("//Timeline/s##time", 1.6)
        shot(ctx, "guide_6_blend.png")

    rp = studio.make_runner_params(st, size=SIZE, remember_layout=False)
    studio.open_window(lambda: testing.run(test_function=test, runner_params=rp, add_ons_params=studio.add_ons()))
    # 6. Render the saved unit (headless, the same renderer).
    if "my_smile" in unit_path:
        out = out_dir / "guide_7_render.png"
        subprocess.run([sys.executable, "-m", "app.cli", "sheet", str(unit_path["my_smile"]), "happy", "vowel_o",
                        "-o", str(out)], check=False)
        if out.exists():
            made.append(out)
    return made


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else Path("docs")
    from app.resources import presets_dir

    from . import app as studio

    with tempfile.TemporaryDirectory() as tmp:
        os.environ["MIEN_DATA_DIR"] = os.environ["MIEN_CONFIG_DIR"] = tmp
        for p in make(out):
            print(f"wrote {p}")
    # The README's picture: the studio with a preset loaded, at its end state, and an empty user library.
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["MIEN_DATA_DIR"] = os.environ["MIEN_CONFIG_DIR"] = tmp
        readme = out / "studio.png"
        studio.screenshot(readme, str(presets_dir() / "happy_o.yaml"), frames=40, size=SIZE, at_time=-1.0)
        print(f"wrote {readme}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
