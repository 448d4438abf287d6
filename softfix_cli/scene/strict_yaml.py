"""The YAML dialect of scene configs: YAML's safe loader, stricter where YAML would guess.

`StrictLoader` (for `yaml.load(text, Loader=StrictLoader)`) refuses a key given twice and YAML
1.1's base-60 numbers, and reads `1e-3` as a number; the errors it raises are PyYAML's, with the
line they are on.
"""

from __future__ import annotations

import re
from typing import Any

import yaml


class StrictLoader(yaml.SafeLoader):
    """YAML's safe loader, refusing a key given twice in one mapping (YAML would keep the last),
    with anchors, aliases and merge keys (`<<: *base`) as YAML defines them (a key written in the
    mapping overrides a merged one), `1e-3` and `2E6` read as numbers (YAML 1.1 wants a dot and
    would make them strings), and YAML 1.1's base-60 numbers refused (`time_limit: 1:30` would
    silently be 90 s)."""


def _mapping(loader: StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue  # (`<<`: merged by construct_mapping below)
        key = loader.construct_object(key_node, deep=deep)
        if not isinstance(key, (str, int, float, bool, type(None))):
            continue  # (an unhashable key: construct_mapping reports it)
        if key in seen:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f"key {key!r} given twice (line {mark.line + 1})", mark
            )
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


def _number(loader: StrictLoader, node: yaml.ScalarNode) -> Any:
    """An int or float scalar, refusing YAML 1.1's base-60 form (`1:30` is 90 there)."""
    construct = (
        yaml.SafeLoader.construct_yaml_int
        if node.tag.endswith(":int")
        else yaml.SafeLoader.construct_yaml_float
    )
    value = construct(loader, node)
    if ":" in str(node.value):
        why = f"{node.value!r} is a base-60 number in YAML 1.1 (it would read as {value:g}); write the number"
        raise yaml.constructor.ConstructorError(None, None, why, node.start_mark)
    return value


StrictLoader.add_constructor("tag:yaml.org,2002:int", _number)
StrictLoader.add_constructor("tag:yaml.org,2002:float", _number)
StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"), list("-+0123456789")
)
