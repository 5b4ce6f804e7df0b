"""Reading back the provenance a product carries (``python -m pipeline info FILE``)."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import ProductError


def _flatten(prov: dict) -> dict:
    out = {}
    inputs = prov.get("input_sha256", {})
    if isinstance(inputs, str):
        try:
            inputs = json.loads(inputs)
        except json.JSONDecodeError:
            inputs = {}
    for key in ("software", "software_version", "pipeline_stage", "history", "inputs_combined_sha256"):
        if key in prov:
            out[key] = prov[key]
    params = prov.get("parameters")
    if isinstance(params, str):
        try:
            params = json.loads(params)
        except json.JSONDecodeError:
            pass
    if params is not None:
        out["parameters"] = json.dumps(params, sort_keys=True)
    out["inputs"] = f"{len(inputs)} files"
    for name, digest in sorted(inputs.items()):
        out[f"  {name}"] = digest
    return out


def read_provenance(path) -> dict:
    """Provenance of a NetCDF product, a JSON summary or a QA PNG, as ordered key/values."""
    path = Path(path)
    if not path.exists():
        raise ProductError(path, "file is missing")
    suffix = path.suffix.lower()
    if suffix == ".nc":
        from .netcdf import read_dataset

        attrs = dict(read_dataset(path).attrs)
        if "software_version" not in attrs:
            raise ProductError(path, "carries no pipeline provenance")
        return {"file": str(path), "title": attrs.get("title", ""), **_flatten(attrs)}
    if suffix == ".json":
        try:
            doc = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise ProductError(path, "not valid JSON") from None
        if not isinstance(doc, dict) or "provenance" not in doc:
            raise ProductError(path, "carries no pipeline provenance")
        return {"file": str(path), **_flatten(doc["provenance"])}
    if suffix == ".png":
        from PIL import Image

        try:
            with Image.open(path) as image:
                text = dict(getattr(image, "text", {}))
        except OSError:
            raise ProductError(path, "not a readable PNG") from None
        if "Comment" not in text:
            raise ProductError(path, "carries no pipeline provenance")
        try:
            prov = json.loads(text["Comment"])
        except json.JSONDecodeError:
            raise ProductError(path, "provenance text is not JSON") from None
        return {"file": str(path), **_flatten(prov)}
    raise ProductError(path, "not a product this pipeline writes (.nc, .json or .png)")
