"""A campaign's directory: what it runs and what it found, written case by case.

Layout of ``DIR``:

- ``campaign.yaml``: the spec as given; ``campaign.json``: the validated campaign (its variations,
  the paths read back, the case ids in order);
- ``cases/<id>/plan.yaml``: the case's fully resolved plan (a comment on top gives the campaign,
  the seed and the values; ``lss simulate --plan`` runs it); ``cases/<id>/case.json``: id, SHA-256,
  seed, sample, grid point, requested values; ``cases/<id>/types.yaml``: its derived types, if any
  (seed format, for ``lss db import``);
- ``cases/<id>/result.json``: the case's result row, written atomically once it has run (its
  presence is what "done" means: a campaign run again skips those cases);
  ``cases/<id>/result.npz``: its histories (``--keep-histories``, the arrays ``lss simulate`` writes);
- ``derived_types.yaml`` and ``substructures.sqlite``: every derived type, and a copy of the
  database with them, for ``lss simulate --database DIR/substructures.sqlite``;
- ``results.parquet``: the table, rebuilt from the result files (lss_cli.campaign_table).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import yaml

from lss_core.campaign.cases import Case
from lss_core.campaign.spec import Campaign
from lss_core.campaign.types import import_document
from lss_core.durable_files import fsync_directory

CASES = "cases"
PLAN_FILE = "plan.yaml"
CASE_FILE = "case.json"
RESULT_FILE = "result.json"
HISTORY_FILE = "result.npz"
TYPES_FILE = "types.yaml"
DERIVED_TYPES = "derived_types.yaml"
DATABASE_COPY = "substructures.sqlite"


def _json_safe(value):
    """NaN and infinities as None (JSON has neither); containers recursively."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def write_atomic(path: Path, text: str) -> None:
    """``path`` holds ``text`` completely or is untouched (temporary file, fsync, rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        tmp = None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def variation_record(campaign: Campaign, n_stages: int) -> list[dict]:
    """campaign.json's variations: path, kind, relative, the grid values or distribution, instance paths."""
    out = []
    for v in campaign.variations:
        paths = [str(v.path.for_instance(i)) for i in range(n_stages)] if v.path.every else [str(v.path)]
        out.append(
            {
                "path": str(v.path),
                "kind": "grid" if v.is_grid else "distribution",
                "relative": v.relative,
                "values": list(v.values) if v.is_grid else None,
                "distribution": None if v.is_grid else v.distribution.model_dump(exclude_none=True),
                "instances": paths,
            }
        )
    return out


class CampaignDirectory:
    """The files of one campaign directory (see the module docstring)."""

    def __init__(self, root) -> None:
        self.root = Path(root)

    def case_dir(self, case_id: str) -> Path:
        return self.root / CASES / case_id

    def plan_file(self, case_id: str) -> Path:
        return self.case_dir(case_id) / PLAN_FILE

    def result_file(self, case_id: str) -> Path:
        return self.case_dir(case_id) / RESULT_FILE

    def history_file(self, case_id: str) -> Path:
        return self.case_dir(case_id) / HISTORY_FILE

    @property
    def database_copy(self) -> Path:
        return self.root / DATABASE_COPY

    # -- writing ---------------------------------------------------------------------

    def write_campaign(self, campaign: Campaign, cases: list[Case], n_stages: int, spec_text: str) -> dict:
        """campaign.yaml and campaign.json (the case ids in order); returns the record."""
        record = {
            "name": campaign.name,
            "description": campaign.description,
            "source": campaign.source,
            "plan": str(campaign.plan),
            "method": campaign.method,
            "seed": campaign.seed,
            "samples": campaign.samples,
            "settle_threshold": campaign.settle_threshold,
            "n_stages": n_stages,
            "variations": variation_record(campaign, n_stages),
            "cases": [c.id for c in cases],
            "base": next(c.id for c in cases if c.base),
        }
        write_atomic(self.root / "campaign.yaml", spec_text)
        write_atomic(self.root / "campaign.json", json.dumps(_json_safe(record), indent=1) + "\n")
        return record

    def write_case(self, case: Case, campaign: Campaign) -> None:
        """plan.yaml (with its header), case.json and types.yaml of ``case`` (unchanged files are left)."""
        d = self.case_dir(case.id)
        values = ", ".join(f"{k} = {v!r}" for k, v in case.requested.items()) or "none (the base plan)"
        reproduce = f"lss simulate --plan {self.plan_file(case.id)}"
        if case.types:
            reproduce += f" --database {self.database_copy}"
        for option, value in case.run.items():
            reproduce += f" --{option.replace('_', '-')} {value}"
        header = (
            f"# Campaign {campaign.name}, case {case.id} (sha256 {case.sha256}), seed {case.seed}"
            + (f", sample {case.sample}" if case.sample is not None else "")
            + f"\n# Values: {values}\n# Reproduce: {reproduce}\n"
        )
        if case.error:
            header += f"# Not a valid plan: {case.error}\n"
        files = {
            PLAN_FILE: header + yaml.safe_dump(case.plan, sort_keys=False, allow_unicode=True),
            CASE_FILE: json.dumps(_json_safe(case.record(campaign.name)), indent=1) + "\n",
        }
        if case.types:
            files[TYPES_FILE] = yaml.safe_dump(import_document(case.types), sort_keys=False)
        for name, text in files.items():
            path = d / name
            if not path.is_file() or path.read_text(encoding="utf-8") != text:
                write_atomic(path, text)

    def write_derived_types(self, cases: list[Case]) -> Path | None:
        """derived_types.yaml: every case's derived types in one seed-format file; None if there are none."""
        types = {}
        for c in cases:
            types.update(c.types)
        if not types:
            return None
        path = self.root / DERIVED_TYPES
        write_atomic(path, yaml.safe_dump(import_document(types), sort_keys=False))
        return path

    def write_result(self, row: dict, result=None) -> None:
        """The case's result.json (atomically) and, given ``result``, its result.npz first."""
        case_id = row["id"]
        if result is not None:
            fd, tmp = tempfile.mkstemp(prefix=".result.", suffix=".tmp.npz", dir=self.case_dir(case_id))
            os.close(fd)
            try:
                result.save(tmp)
                os.replace(tmp, self.history_file(case_id))
            finally:
                if os.path.exists(tmp):
                    os.unlink(tmp)
        write_atomic(self.result_file(case_id), json.dumps(_json_safe(row), indent=1) + "\n")
        fsync_directory(self.case_dir(case_id))

    # -- reading ---------------------------------------------------------------------

    def campaign_record(self) -> dict:
        path = self.root / "campaign.json"
        if not path.is_file():
            from lss_core.errors import InputError

            raise InputError(str(self.root), "campaign.json", None, "not a campaign directory (no campaign.json)")
        return json.loads(path.read_text(encoding="utf-8"))

    def finished(self, case_ids) -> set[str]:
        """The ids among ``case_ids`` whose result.json exists."""
        return {c for c in case_ids if self.result_file(c).is_file()}

    def rows(self) -> list[dict]:
        """One record per finished case of the campaign, in case order: case.json merged with result.json."""
        out = []
        for case_id in self.campaign_record()["cases"]:
            result = self.result_file(case_id)
            if not result.is_file():
                continue
            case = json.loads((self.case_dir(case_id) / CASE_FILE).read_text(encoding="utf-8"))
            row = json.loads(result.read_text(encoding="utf-8"))
            out.append({**case, **row})
        return out
