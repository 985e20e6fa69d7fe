#!/usr/bin/env bash
# Says exactly which Debian/Ubuntu packages are missing for headless rendering (EGL + Mesa's software
# renderer) and, for the tests, the virtual X server the GUI tests run under.
set -u
mode=${1:-test}
missing=()
have_lib() { ldconfig -p 2>/dev/null | grep -q "$1"; }
have_lib 'libEGL.so.1' || missing+=(libegl1)
have_lib 'libGL.so.1' || missing+=(libgl1)
dri=no
for f in /usr/lib/*/dri/swrast_dri.so /usr/lib/dri/swrast_dri.so; do [ -e "$f" ] && dri=yes; done
[ "$dri" = yes ] || missing+=(libgl1-mesa-dri)
for lib in libXrandr.so.2:libxrandr2 libXinerama.so.1:libxinerama1 libXcursor.so.1:libxcursor1 \
           libXi.so.6:libxi6 libXxf86vm.so.1:libxxf86vm1; do
  have_lib "${lib%%:*}" || missing+=("${lib##*:}")
done
if [ "$mode" = test ]; then
  command -v xvfb-run >/dev/null 2>&1 || missing+=(xvfb)
  command -v xauth >/dev/null 2>&1 || missing+=(xauth)
  # node + npm run the Khronos glTF validator in the export tests
  command -v node >/dev/null 2>&1 || missing+=(nodejs)
  command -v npm >/dev/null 2>&1 || missing+=(npm)
  # optional: the exported GLB is checked in headless Blender when it is there (tests/test_blender.py)
  command -v blender >/dev/null 2>&1 || echo "mien: note: no blender, so tests/test_blender.py will be skipped" \
    "(sudo apt-get install -y blender python3-numpy)" >&2
  command -v chromium >/dev/null 2>&1 || echo "mien: note: no chromium, so tests/test_threejs.py will be skipped" \
    "(sudo apt-get install -y chromium)" >&2
fi
python3 -c 'import venv, ensurepip' >/dev/null 2>&1 || missing+=(python3 python3-venv)
if [ ${#missing[@]} -gt 0 ]; then
  echo "mien: missing system packages; install them with:" >&2
  echo "  sudo apt-get install -y ${missing[*]}" >&2
  exit 2
fi
