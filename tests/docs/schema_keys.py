"""Print every key the config accepts with its default (JSON), walked from pydantic's JSON schema independently
of the docs generator (which reads the field annotations; ``[model]`` and ``[initial]`` of every registered
model), and each registered model's JSON schema.
Run in a fresh interpreter by tests/docs/test_site.py."""
from __future__ import annotations

import json


def schema_keys() -> dict[str, object]:
    """Every key the config accepts, with its default, walked from pydantic's JSON schema (independently of the
    generator, which reads the field annotations)."""
    from lipidflow.config import RunConfig, initial_config_class, model_config_class
    from lipidflow.models import registry

    out: dict[str, object] = {}

    def walk(schema, defs, prefix):
        for name, prop in schema.get("properties", {}).items():
            key = f"{prefix}.{name}" if prefix else name
            out.setdefault(key, prop.get("default", "<none>"))
            for sub in _tables_in(prop, defs):
                walk(sub[1], defs, key + ("[]" if sub[0] else ""))

    def _tables_in(prop, defs, in_list=False):
        if "$ref" in prop:
            yield in_list, defs[prop["$ref"].split("/")[-1]]
        for alt in prop.get("anyOf", []):
            yield from _tables_in(alt, defs, in_list)
        if prop.get("type") == "array" and "items" in prop:
            yield from _tables_in(prop["items"], defs, True)

    full = RunConfig.model_json_schema()
    for section, ref in full["properties"].items():
        if section == "model":
            continue
        walk(full["$defs"][ref["$ref"].split("/")[-1]] if "$ref" in ref else ref, full["$defs"], section)
    for name in registry():   # [model] and [initial] depend on the model
        for section, cls in (("model", model_config_class(name)), ("initial", initial_config_class(name))):
            s = cls.model_json_schema()
            walk(s, s.get("$defs", {}), section)
    return out


if __name__ == "__main__":
    from lipidflow.config import model_config_class
    from lipidflow.models import registry

    print(json.dumps({"keys": schema_keys(),
                      "models": {name: model_config_class(name).model_json_schema() for name in registry()}}))
