"""The config's reference, as ``prehension-rs config --doc`` prints it.

Every key with its unit, default, allowed values and meaning comes from the core's schema
(:func:`prehension_rs._native.config_schema`), the same table the core's validators check
against; this module only lays it out, as text or as the Markdown of ``docs/config.md``.
"""

from __future__ import annotations

from collections.abc import Iterator

from prehension_rs._native import config_schema

#: The first lines of ``docs/config.md``.
_MARKDOWN_HEAD = """\
# Config reference

Every key of a config file, with its unit, default, allowed values and meaning, by
section. Generated from the core's schema, the table that validation checks against:
`prehension-rs config --doc --markdown > docs/config.md` (a test keeps the two equal).
`prehension-rs config --preset paper` prints every value in full; a run saves its own
`config.toml`. Sizes in `m`, angles in `deg`; a key with no unit is a plain number, a
switch or a name. The `[object]` keys are those of `scene.test_object` and of each entry
of `analysis.test_objects`.
"""


def _sections() -> Iterator[tuple[str, str, list[dict[str, str]]]]:
    """(section, its meaning, its keys) in config order."""
    keys = config_schema()
    order: list[str] = []
    for k in keys:
        if k["section"] not in order:
            order.append(k["section"])
    for name in order:
        rows = [k for k in keys if k["section"] == name]
        yield name, rows[0]["section_meaning"], rows


def render_text() -> str:
    """The reference as plain text: per key, ``name = default unit``, its allowed values and
    its meaning."""
    lines: list[str] = []
    for name, meaning, rows in _sections():
        lines += [f"[{name}]  {meaning}"]
        for k in rows:
            default = k["default"] or "(no default)"
            unit = f" {k['unit']}" if k["unit"] else ""
            lines += [
                f"  {k['name']} = {default}{unit}",
                f"      allowed: {k['allowed']}",
                f"      {k['meaning']}",
            ]
        lines.append("")
    return "\n".join(lines)


def _cell(text: str) -> str:
    return text.replace("|", "\\|") if text else "-"


def render_markdown() -> str:
    """The reference as Markdown: one table per section (the text of ``docs/config.md``)."""
    lines = [_MARKDOWN_HEAD]
    for name, meaning, rows in _sections():
        lines += [f"## `[{name}]`", "", meaning[0].upper() + meaning[1:] + ".", ""]
        lines += ["| key | unit | default | allowed | meaning |", "|---|---|---|---|---|"]
        for k in rows:
            default = f"`{k['default']}`" if k["default"] else "-"
            cells = [f"`{k['name']}`", _cell(k["unit"]), _cell(default)]
            cells += [_cell(k["allowed"]), _cell(k["meaning"])]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
