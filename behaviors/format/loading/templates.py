"""``templates:`` and ``use:``: task entries expanded into drafts (template chain applied, entry keys win)."""

from __future__ import annotations

from dataclasses import dataclass, field

from wbosc.behaviors.format.loading.context import Context
from wbosc.behaviors.format.loading.nodes import mapping, string
from wbosc.controller.problems import Span, unknown_name_hint
from wbosc.controller.yaml_source import YMap, YNode, YScalar

Item = tuple[YScalar, YNode]  # (key node, value node)


@dataclass
class Draft:
    """A task definition after ``use:`` expansion and ``base:`` merging, not yet checked."""

    items: dict[str, Item]
    span: Span
    template: str | None = None
    inherited: set[str] = field(default_factory=set)

    @property
    def name(self) -> str | None:
        entry = self.items.get("name")
        if entry and isinstance(entry[1], YScalar) and isinstance(entry[1].value, str):
            return entry[1].value
        return None


def load_templates(ctx: Context, node: YNode | None) -> None:
    templates = mapping(ctx, node, "templates")
    if templates is None:
        return
    for name, (_key, value) in templates.items.items():
        body = mapping(ctx, value, f"template '{name}'")
        if body is not None:
            ctx.templates[name] = body


def expand(ctx: Context, entry: YMap, what: str, stack: tuple[str, ...] = ()) -> Draft | None:
    """A task entry with its ``use:`` template chain applied (entry keys win)."""
    use_node = entry.get("use")
    if use_node is None:
        return Draft(dict(entry.items), entry.span)
    template = string(ctx, use_node, f"{what}: use")
    if template is None:
        return None
    if template not in ctx.templates:
        ctx.err(use_node, f"unknown template '{template}'", unknown_name_hint(template, ctx.templates))
        return None
    if template in stack:
        ctx.err(use_node, "template cycle: " + " -> ".join(stack + (template,)))
        return None
    ctx.used_templates.add(template)
    base = expand(ctx, ctx.templates[template], f"template '{template}'", stack + (template,))
    if base is None:
        return None
    items = dict(base.items)
    items.update({k: v for k, v in entry.items.items() if k != "use"})
    if "name" not in items:
        items["name"] = (YScalar(use_node.span, "name"), YScalar(use_node.span, template))
    own = set(entry.items)
    return Draft(items, entry.span, template, {k for k in items if k not in own} - {"use"})
