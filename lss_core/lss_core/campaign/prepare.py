"""Preparing a campaign directory: generate the cases, write their files, make the tasks of the missing ones."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from lss_core.campaign.cases import Case, CaseBuilder
from lss_core.campaign.runner import case_task
from lss_core.campaign.spec import Campaign
from lss_core.campaign.store import CampaignDirectory
from lss_core.campaign.types import campaign_database, stored_spec


@dataclass
class PreparedCampaign:
    """The cases of a campaign in its directory, and the tasks still to run."""

    campaign: Campaign
    directory: CampaignDirectory
    cases: list[Case]
    paths: list[str]
    database: Path | None  # the database copy with the derived types (for lss simulate), if any
    done: set
    tasks: list[dict]

    @property
    def pending(self) -> list[Case]:
        return [c for c in self.cases if c.id not in self.done]


def prepare_campaign(
    campaign: Campaign,
    out,
    db,
    keep_histories: bool = False,
    retry_failed: bool = False,
    task_database=None,
) -> PreparedCampaign:
    """Generate ``campaign``'s cases against the open database ``db`` and write them into ``out``.

    Cases whose result.json exists are done and get no task (unless ``retry_failed`` and the
    result is ``failed``). With derived types, ``out/substructures.sqlite`` (a copy of ``db`` with
    them, for ``lss simulate`` of a case) is made. The tasks name ``task_database`` (default
    ``db``'s path; ``""``: each worker's own default database, for workers on other machines): the
    workers load the stored types from it and build the derived ones from their definitions.
    """
    import json

    directory = CampaignDirectory(out)
    builder = CaseBuilder(campaign, db.sequence, lambda name: stored_spec(db, name))
    cases = builder.cases()
    spec_text = Path(campaign.source).read_text(encoding="utf-8")
    record = directory.write_campaign(campaign, cases, builder.n_stages, spec_text)
    paths = [p for v in record["variations"] for p in v["instances"]]
    for case in cases:
        directory.write_case(case, campaign)
    derived = directory.write_derived_types(cases)
    database = None
    if derived is not None:
        database = campaign_database(Path(db.path), directory.database_copy, derived)
    if task_database is None:
        task_database = db.path
    elif task_database == "":
        task_database = None
    done = directory.finished(c.id for c in cases)
    if retry_failed:
        for case_id in list(done):
            row = json.loads(directory.result_file(case_id).read_text(encoding="utf-8"))
            if row.get("status") != "ok":
                done.discard(case_id)
    tasks = [
        case_task(c, paths, campaign.method, task_database, campaign.settle_threshold, keep_histories)
        for c in cases
        if c.id not in done
    ]
    return PreparedCampaign(campaign, directory, cases, paths, database, done, tasks)


def run_serial(prepared: PreparedCampaign, on_row=None) -> list[dict]:
    """Run the pending tasks one after the other in this process, writing each result; returns the rows."""
    from lss_core.campaign.runner import run_case

    rows = []
    for task in prepared.tasks:
        out = run_case(task)
        prepared.directory.write_result(out["row"], out["result"])
        prepared.done.add(out["row"]["id"])
        rows.append(out["row"])
        if on_row is not None:
            on_row(out["row"])
    return rows
