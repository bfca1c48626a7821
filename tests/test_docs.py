"""The documentation site: ``make docs`` (mkdocs build --strict: every warning is an
error) builds it; a headless Chromium opens it and finds the ``nsctrl.Robot`` page with
its methods, and the front page with the README's two commands.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


# -- the site --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                           str(out)], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


@pytest.mark.slow
def test_the_site_builds_with_every_module_and_exported_name(site):
    api = {p.stem for p in (site / "api").glob("*.html")}
    assert {"nsctrl.Robot", "nsctrl.simulate", "nsctrl.Controller"} <= api
    assert any(a.startswith("nsctrl.study") for a in api)
    text = (site / "index.html").read_text()
    assert "make sim" in text and "make test" in text


@pytest.mark.slow
def test_the_robot_page_shows_its_methods_in_a_browser(site):
    sys.path.insert(0, str(Path(__file__).parent))
    from browser import Browser, chromium
    exe, reason = chromium()
    if exe is None:
        from ci_policy import missing

        missing("chromium (Debian's package: apt-get install chromium)", reason)
    with Browser(exe, width=1200, height=900) as b:
        b.open((site / "api" / "nsctrl.Robot.html").as_uri(), wait=1.0)
        title = b.evaluate("document.querySelector('h1').textContent")
        methods = b.evaluate(
            "Array.from(document.querySelectorAll('h2[id], h3[id]')).map(e => e.id)")
        assert "nsctrl.Robot" in title
        short = {m.rsplit(".", 1)[-1] for m in methods if ".Robot." in m}
        assert {"from_urdf", "panda", "R", "S", "g", "J", "forward_dynamics"} <= short, methods
        assert not b.errors(), b.errors()
        offsite = [u for u in b.requested_urls() if not u.startswith(("file:", "data:"))]
        assert not offsite, offsite  # the site works offline
        b.open((site / "index.html").as_uri(), wait=1.0)
        links = b.evaluate("Array.from(document.querySelectorAll('nav a')).map(a => a.textContent.trim())")
        assert any("nsctrl.Robot" in a for a in links), links
