"""mkdocs hook: the pages that must not drift from the code are generated at build time.

- ``<!-- sandframe:parameters -->`` becomes the scene parameter reference: every key of
  [run], [bedrock], [sweep], [outputs] and [analysis] (master.cosim.scene.SCHEMA with its
  KEY_DOCS) and every [soil] and [structure] parameter (the FMUs' own parameter tables, the
  same declarations the FMUs register their variables from), with type and default.
- ``<!-- sandframe:results -->`` becomes the table of docs/results/*/manifest.json.
- ``changelog.md`` is the repository's CHANGELOG.md.
- ``<!-- sandframe:include results/NAME/FILE.md -->`` becomes that result's table.

It also keeps reproduce's table labels from reading as Markdown reference links.
"""

import json
import re
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[2]


def _cell(value) -> str:
    if value is None or value == "":
        return ""
    if isinstance(value, tuple | list):
        return "`" + " ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value) + "`"
    if isinstance(value, str):
        return f"`{value!r}`"
    return f"`{value:g}`" if isinstance(value, float) else f"`{value}`"


def parameters_markdown() -> str:
    from master.cosim.scene import KEY_DOCS, SCHEMA, core_tables, key_defaults

    defaults = key_defaults()
    out = []
    for section, keys in KEY_DOCS.items():
        out += [f"### [{section}]", "", "| key | default | meaning |", "|---|---|---|"]
        for key in SCHEMA[section]:
            out.append(f"| `{key}` | {_cell(defaults.get(section, {}).get(key))} | {keys[key]} |")
        out.append("")
    soil, frame = core_tables()
    for section, table in (("soil", soil), ("structure", frame)):
        out += [f"### [{section}]", "", "| key | type | default | meaning |", "|---|---|---|---|"]
        for p in table:
            text = p.description.replace("|", "/")
            out.append(f"| `{p.name}` | {p.kind} | {_cell(p.default)} | {text} |")
        out.append("")
    return "\n".join(out)


def results_markdown() -> str:
    rows = ["| result | what | regenerate | code version | machine | date |", "|---|---|---|---|---|---|"]
    for manifest in sorted((ROOT / "docs" / "results").glob("*/manifest.json")):
        m = json.loads(manifest.read_text())
        name = manifest.parent.name
        rows.append(
            f"| [{name}](../results/{name}/{m['main']}) | {m['what']} | `{m['regenerate']}` | "
            f"`{m['code_version']}` | {m['machine']} | {m['date']} |"
        )
    return "\n".join(rows)


def on_files(files, config):
    # CHANGELOG.md links into docs/ from the repository's root; the page sits in docs/ itself
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8").replace("](docs/", "](")
    files.append(File.generated(config, "changelog.md", content=text))
    return files


INCLUDE = re.compile(r"<!-- sandframe:include (\S+) -->")


def include_results(markdown: str) -> str:
    """``<!-- sandframe:include results/NAME/FILE.md -->`` becomes that file's text: a page shows
    a result's own table, not a copy of it that could drift."""

    def text(m):
        path = ROOT / "docs" / m[1]
        if not path.is_file():
            raise FileNotFoundError(f"sandframe:include names {m[1]}, which is not in docs/")
        return path.read_text(encoding="utf-8")

    return INCLUDE.sub(text, markdown)


def on_page_markdown(markdown, page, config, files):
    markdown = include_results(markdown)
    # reproduce's row labels end in "[%] [steady, from 1.5 s]", which Markdown would read as a
    # reference link: keep them text
    markdown = markdown.replace("] [steady", "] \\[steady")
    if "<!-- sandframe:parameters -->" in markdown:
        markdown = markdown.replace("<!-- sandframe:parameters -->", parameters_markdown())
    if "<!-- sandframe:results -->" in markdown:
        markdown = markdown.replace("<!-- sandframe:results -->", results_markdown())
    return markdown
