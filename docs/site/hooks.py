"""MkDocs hooks of the documentation site (mkdocs.yml): the front page from README.md and
one API page per public module of nsctrl, so that neither is written twice and the
reference cannot fall behind the package.

* ``index.md`` is README.md with its ``docs/`` links made relative to the site.
* ``api/nsctrl.<Name>.md`` for each name ``import nsctrl`` exports (``nsctrl.Robot``,
  ``nsctrl.simulate``, ...), so a user finds them under the names they type;
* ``api/<module>.md`` holds ``::: nsctrl.<module>`` (mkdocstrings renders the numpydoc
  docstrings) for every module and package of nsctrl whose name has no leading
  underscore, found by walking the source tree (nothing is imported);
* the Sphinx roles of the docstrings (``:func:`x```) show as the name alone.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "nsctrl"
#: packages of data files (scenarios, robots, studies, generated C), not of code
DATA = {"nsctrl.scenarios", "nsctrl.robots", "nsctrl.studies", "nsctrl.generated",
        "nsctrl.csrc", "nsctrl.schema"}


def public_modules() -> list[str]:
    """Dotted names of nsctrl's public modules and packages, sorted."""
    names = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if any(p.startswith("_") for p in parts) or parts[-1] == "__main__":
            continue
        name = ".".join(parts)
        if not any(name == d or name.startswith(d + ".") for d in DATA):
            names.append(name)
    return names


def front_page() -> str:
    """README.md with links into docs/ made relative to the site's root; a link to another
    file of the repository (not part of the site) becomes its path in code."""
    text = (ROOT / "README.md").read_text()
    text = re.sub(r"\]\(docs/", "](", text)

    def outside(m: re.Match) -> str:
        label, target = m.group(1), m.group(2)
        if target.startswith(("http:", "https:", "#")) or (ROOT / "docs" / target.split("#")[0]).exists():
            return m.group(0)
        return f"{label} (`{target}` in the repository)"

    return re.sub(r"(?<!!)\[([^\]]+)\]\(([^)\s]+)\)", outside, text)


def api_page(name: str) -> str:
    """The page of module ``name``; the names nsctrl exports from it have their own page
    (:func:`top_page`) and are linked, not repeated."""
    own = [n for n, m in exported().items() if f"nsctrl.{m}" == name]
    if not own:
        return f"# `{name}`\n\n::: {name}\n"
    links = ", ".join(f"[`nsctrl.{n}`](nsctrl.{n}.md)" for n in own)
    filters = ", ".join(['"!^_"'] + [f'"!^{n}$"' for n in own])
    return (f"# `{name}`\n\nAlso defined here: {links}.\n\n"
            f"::: {name}\n    options:\n      filters: [{filters}]\n")


def exported() -> dict[str, str]:
    """The names ``import nsctrl`` offers (its lazy ``_EXPORTS``: name -> module), read
    from nsctrl/__init__.py without importing it."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    names: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "_EXPORTS"
                                                for t in node.targets):
            names.update(ast.literal_eval(node.value))
        elif (isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Subscript)
              and getattr(node.targets[0].value, "id", None) == "_EXPORTS"):
            names[ast.literal_eval(node.targets[0].slice)] = ast.literal_eval(node.value)
    return dict(sorted(names.items()))


def top_page(name: str, module: str) -> str:
    """The page of ``nsctrl.<name>`` (defined in ``nsctrl.<module>``)."""
    return (f"# `nsctrl.{name}`\n\n`import nsctrl; nsctrl.{name}` (defined in "
            f"[`nsctrl.{module}`](nsctrl.{module}.md))\n\n"
            f"::: nsctrl.{module}.{name}\n    options:\n      show_root_heading: false\n")


def on_files(files, config):
    files.append(File.generated(config, "index.md", content=front_page()))
    for name in public_modules():
        files.append(File.generated(config, f"api/{name}.md", content=api_page(name)))
    for name, module in exported().items():
        files.append(File.generated(config, f"api/nsctrl.{name}.md", content=top_page(name, module)))
    return files


#: the guides in reading order; a page of docs/ not listed here follows them alphabetically
ORDER = ("interpretation.md", "controller.md", "spatial.md", "usage.md", "configuration.md",
         "results.md", "study-results.md", "studies.md", "performance.md", "development.md",
         "troubleshooting.md")


def on_config(config):
    top = [{f"nsctrl.{name}": f"api/nsctrl.{name}.md"} for name in exported()]
    api = [{"import nsctrl": top}] + [{name: f"api/{name}.md"} for name in public_modules()]
    pages = sorted(p.name for p in (ROOT / "docs").glob("*.md"))
    guides = [p for p in ORDER if p in pages] + [p for p in pages if p not in ORDER]
    config["nav"] = [{"Home": "index.md"},
                     {"Guides": guides},
                     {"API reference": api}]
    return config


SPHINX_ROLE = re.compile(r":(?:meth|func|class|mod|attr|data|exc|obj):(?=<code>)")


def on_page_content(html, page, config, files):
    """The docstrings cite with Sphinx roles (:func:`x`): the site shows the name only."""
    html = SPHINX_ROLE.sub("", html)
    return re.sub(r"<code>~(?:[\w.]+\.)?(\w+)</code>", r"<code>\1</code>", html)
