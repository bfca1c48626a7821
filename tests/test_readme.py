"""The README's Python example runs as written (the README stays true)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no python example"
    namespace: dict = {}
    for code in blocks:
        exec(compile(code, str(README), "exec"), namespace)
    result = namespace["result"]
    assert np.linalg.norm(result.x[-1] - result.x_cmd[-1]) < 1e-4
    assert namespace["tau"].shape == (4,)
