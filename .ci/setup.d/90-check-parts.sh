#!/usr/bin/env bash
# Every part of the suite is there: one line naming each missing one, exit 1 if any.
set -euo pipefail
.venv/bin/python - <<'PY'
import importlib, shutil, sys

parts = {  # module -> part
    "pytest": "pytest", "hypothesis": "Hypothesis", "pinocchio": "Pinocchio (pip: pin)",
    "mujoco": "MuJoCo", "distributed": "Dask (dask[distributed])", "pandas": "pandas",
    "pyarrow": "pyarrow", "meshcat": "meshcat", "imageio_ffmpeg": "ffmpeg (imageio-ffmpeg)",
    "sympy": "SymPy (derive extra)", "psutil": "psutil",
    "pylibfranka": "pylibfranka (franka extra)", "jsonschema": "jsonschema",
    "mkdocs": "MkDocs (docs extra)", "mkdocstrings_handlers.python": "mkdocstrings-python",
}
bad = []
for module, part in parts.items():
    try:
        importlib.import_module(module)
    except ImportError as exc:
        bad.append(f"missing part: {part} (import {module}: {exc})")
try:
    import imageio_ffmpeg
    imageio_ffmpeg.get_ffmpeg_exe()
except Exception as exc:  # noqa: BLE001 - any failure to find the binary names the part
    bad.append(f"missing part: ffmpeg binary (imageio_ffmpeg.get_ffmpeg_exe(): {exc})")
for program in ("cc", "make"):
    if shutil.which(program) is None:
        bad.append(f"missing part: {program} (apt-get install build-essential)")
if not (shutil.which("chromium") or shutil.which("chromium-browser")):
    bad.append("missing part: chromium (.ci/setup.d/20-chromium.sh)")
print("\n".join(bad) if bad else "every part of the test suite is installed", file=sys.stderr)
sys.exit(1 if bad else 0)
PY
