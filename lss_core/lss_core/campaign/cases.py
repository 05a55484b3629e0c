"""The cases of a campaign: the base plan's YAML with each case's values applied, resolved and hashed.

A case's plan is the base plan's mapping with the values set at their paths
(:mod:`lss_core.campaign.paths`), its ``sequence`` expanded into explicit
``stages`` (so the case does not depend on the database's sequence table),
validated by :func:`lss_core.plan.parse_plan` and written back *fully
resolved*: every field the schema fills in is written out, and parsing the
resolved mapping again gives the same Plan (checked). The case's identity is
the SHA-256 of the resolved plan's canonical JSON (keys sorted, no spaces):
the same values give the same id in any campaign, which is how a campaign
run again skips the cases it has.

Grid variations combine as a full factorial; with distributions every grid
point is run with each of the ``samples`` draws. Sample j draws from its own
generator, ``numpy.random.default_rng(seed_j)`` with ``seed_j`` the first
32-bit word of ``SeedSequence(campaign seed).spawn(samples)[j]``, variation
by variation in the spec's order (a ``stages[*]`` path draws one value per
instance, first to last): ``seed_j`` alone gives the case's values again, and
every grid point sees the same draws (common random numbers). The base plan
itself is always a case (``base``), marked in the report's figures.
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from lss_core.campaign.canonical import sha256_of
from lss_core.campaign.paths import PathError, PlanPath, get_value, set_value
from lss_core.campaign.readback import run_option_error, run_options
from lss_core.campaign.spec import Campaign
from lss_core.campaign.types import derived_type_name
from lss_core.errors import InputError
from lss_core.plan import Plan, PlanFileSchema, parse_plan
from lss_core.yaml_io import read_yaml

#: Hex digits of the SHA-256 kept in a case id (the directory name); case.json keeps all 64.
ID_DIGITS = 16


@dataclass
class Case:
    """One case of a campaign.

    Attributes
    ----------
    id : str
        First :data:`ID_DIGITS` hex digits of ``sha256`` (the resolved plan's hash).
    index : int
        Position in the campaign's generation order (the base case is 0).
    grid_point : tuple
        Index of each grid variation's value (empty without grids); None for the base case.
    sample : int or None
        The draw (0 .. samples-1) with distributions, else None.
    seed : int
        The generator seed of the case's draws (a 32-bit word, see the module docstring).
    base : bool
        The base plan itself (no value applied).
    requested : dict
        Path (``stages[*]`` expanded per instance) -> the value set there.
    plan : dict
        The resolved plan file mapping ``{"plan": {...}}``.
    types : dict
        Derived type name -> its seed-form definition (material paths), else empty.
    error : str
        Why the case's plan is not valid ("" when it is): the case is recorded as failed.
    run : dict
        Options of the run set by ``run.<option>`` paths (``timeout_policy``), else empty: not
        part of the plan, given to the run (``lss simulate --timeout-policy``) and hashed with it
        when not the default (the default is the base plan's run).
    """

    id: str
    sha256: str
    index: int
    grid_point: tuple | None
    sample: int | None
    seed: int
    base: bool
    requested: dict
    plan: dict
    types: dict = field(default_factory=dict)
    error: str = ""
    run: dict = field(default_factory=dict)

    def record(self, campaign: str) -> dict:
        """case.json: what the case is (without its plan, which is plan.yaml)."""
        return {
            "campaign": campaign,
            "id": self.id,
            "sha256": self.sha256,
            "index": self.index,
            "grid_point": None if self.grid_point is None else list(self.grid_point),
            "sample": self.sample,
            "seed": self.seed,
            "base": self.base,
            "requested": self.requested,
            "types": sorted(self.types),
            "error": self.error,
            "run": self.run,
        }


def plan_hash(data, run: dict | None = None) -> str:
    """SHA-256 (hex) of the canonical JSON of a resolved plan mapping (:func:`~lss_core.campaign.canonical.canonical_json`).

    With run options (``run``, not empty) the hash is of the plan mapping with them under the key
    ``run``: the same plan run with another timeout policy is another case; without, the plan's alone.
    """
    return sha256_of({**data, "run": run} if run else data)


def sample_seeds(seed: int, samples: int) -> list[int]:
    """The per-sample generator seeds: the first 32-bit word of each of ``samples`` spawned sequences."""
    return [int(s.generate_state(1, dtype=np.uint32)[0]) for s in np.random.SeedSequence(seed).spawn(samples)]


def _python(value):
    """A numpy scalar as the Python number (YAML and JSON write those exactly)."""
    if isinstance(value, np.generic):
        return value.item()
    return value


def expand_sequence(plan: dict, sequences: Callable[[str], list]) -> None:
    """Replace ``sequence`` (+ ``stage_interval``) by explicit ``stages`` in the plan mapping, in place.

    The starts are ``i * stage_interval`` as :func:`lss_core.plan.parse_plan` computes them.
    """
    if plan.get("sequence") is None or plan.get("stages") is not None:
        return
    interval = float(plan.get("stage_interval", 0.0))
    plan["stages"] = [{"type": t, "start": i * interval} for i, t in enumerate(sequences(plan["sequence"]))]
    del plan["sequence"]
    plan.pop("stage_interval", None)


def resolved_plan(plan: dict, source: str) -> tuple[dict, Plan]:
    """The plan mapping with every field the schema fills in, and its Plan; InputError if invalid.

    The resolved mapping parses to the same Plan as ``plan`` (checked: a resolved plan that
    did not would not reproduce the case).
    """
    data = {"plan": plan}
    parsed = parse_plan(data, source)
    dumped = PlanFileSchema.model_validate(data).model_dump(mode="python", exclude_none=True)
    again = parse_plan(dumped, source)
    if replace(again, source="") != replace(parsed, source=""):
        raise InputError(source, "plan", None, "the resolved plan does not parse to the same plan (a schema bug)")
    return dumped, again


class CaseBuilder:
    """Makes the cases of ``campaign`` from its base plan.

    ``sequences``: name -> list of type names (the database's); ``type_spec``: type name -> its
    stored seed-form definition (for material paths and relative material values).
    """

    def __init__(self, campaign: Campaign, sequences: Callable[[str], list], type_spec: Callable[[str], dict]):
        self.campaign = campaign
        self.sequences = sequences
        self.type_spec = type_spec
        raw = read_yaml(campaign.plan)
        if not isinstance(raw, dict) or not isinstance(raw.get("plan"), dict):
            raise InputError(str(campaign.plan), "plan", None, "the file must have a root key 'plan'")
        base = copy.deepcopy(raw["plan"])
        base_plan = parse_plan(raw, str(campaign.plan), sequences)  # the base must be valid itself
        base["name"] = base_plan.name
        self.base = base
        expanded = copy.deepcopy(base)
        expand_sequence(expanded, sequences)
        self.n_stages = len(expanded["stages"])
        self.expanded_base = expanded
        self.resolved_base, _ = resolved_plan(copy.deepcopy(expanded), str(campaign.plan))

    # -- values -----------------------------------------------------------------

    def base_value(self, path: PlanPath, field_name: str):
        """The base plan's (or, for a material path, its type's) value at ``path``, for relative values."""
        src = self.campaign.source
        if path.tokens[0] == "run":
            raise InputError(src, f"{field_name}.relative", True, "a run option is not a number to scale")
        try:
            if path.is_material:
                stage = get_value(self.expanded_base, path.tokens[:2])
                return get_value(self.type_spec(stage["type"]), path.type_tokens)
            return get_value(self.resolved_base["plan"], path.tokens)
        except PathError as exc:
            raise InputError(
                src, f"{field_name}.relative", True, f"the base plan has no value to scale: {exc.reason}"
            ) from None

    def _instances(self, path: PlanPath) -> list[PlanPath]:
        return [path.for_instance(i) for i in range(self.n_stages)] if path.every else [path]

    def grid_axes(self) -> list[list[list[tuple[PlanPath, object]]]]:
        """Per grid variation, per value: the (path, value) pairs it sets (one per instance for stages[*])."""
        axes = []
        for v in self.campaign.grid:
            axis = []
            for x in v.values:
                pairs = []
                for p in self._instances(v.path):
                    value = _python(x)
                    if v.relative:
                        value = _python(self.base_value(p, v.field)) * value
                    pairs.append((p, value))
                axis.append(pairs)
            axes.append(axis)
        return axes

    def draws(self, seed: int) -> list[tuple[PlanPath, object]]:
        """The (path, value) pairs sample ``seed`` sets, in the order they are drawn."""
        rng = np.random.default_rng(seed)
        out = []
        for v in self.campaign.dispersions:
            paths = self._instances(v.path)
            x = v.distribution.draw(rng, len(paths))
            for p, xi in zip(paths, x, strict=True):
                value = float(xi)
                if v.relative:
                    value = float(self.base_value(p, v.field)) * value
                out.append((p, value))
        return out

    # -- one case ---------------------------------------------------------------------

    def make(self, pairs, index: int, grid_point, sample, seed: int, base: bool) -> Case:
        """The case setting ``pairs`` ((path, value), ...) in the base plan."""
        plan = copy.deepcopy(self.base)
        requested = {str(p): v for p, v in pairs}
        source = f"{self.campaign.source} (case {index})"
        error = ""
        types: dict = {}
        run = {p.tokens[1]: v for p, v in pairs if p.tokens[0] == "run"}
        try:
            for p, v in pairs:
                if not p.is_stage and p.tokens[0] != "run":
                    set_value(plan, p.tokens, v)
            expand_sequence(plan, self.sequences)
            material: dict[int, list] = {}
            for p, v in pairs:
                if p.is_material:
                    material.setdefault(p.tokens[1], []).append((p.type_tokens, v))
                elif p.is_stage:
                    set_value(plan, p.tokens, v)
            for i, changes in sorted(material.items()):
                stage = get_value(plan, ("stages", i))
                spec = copy.deepcopy(self.type_spec(stage["type"]))
                for tokens, v in changes:
                    set_value(spec, tokens, v)
                name = derived_type_name(stage["type"], spec)
                types[name] = spec
                plan["stages"][i]["type"] = name
        except PathError as exc:
            raise InputError(self.campaign.source, "campaign.variations", str(pairs[0][0]), exc.reason) from None
        try:
            resolved, _ = resolved_plan(plan, source)
        except InputError as exc:
            resolved, error = {"plan": plan}, str(exc)
        for option, v in run.items():
            error = error or run_option_error(option, v) or ""
        defaults_ = run_options(None)
        digest = plan_hash(resolved, {k: v for k, v in run.items() if v != defaults_[k]})  # a default is no change
        return Case(
            digest[:ID_DIGITS], digest, index, grid_point, sample, seed, base, requested, resolved, types, error, run
        )

    def cases(self) -> list[Case]:
        """Every case, the base plan's first; a case equal to an earlier one (same hash) is dropped
        (the base plan is often a grid point: that case is then marked ``base``)."""
        c = self.campaign
        seeds = sample_seeds(c.seed, c.samples) if c.dispersions else [c.seed]
        out = [self.make([], 0, None, None, c.seed, True)]
        by_id = {out[0].id: out[0]}
        axes = self.grid_axes()
        points = itertools.product(*[range(len(a)) for a in axes])
        for point in points:
            grid_pairs = [pair for k, j in enumerate(point) for pair in axes[k][j]]
            for s, seed in enumerate(seeds):
                pairs = grid_pairs + (self.draws(seed) if c.dispersions else [])
                case = self.make(pairs, len(out), tuple(point), s if c.dispersions else None, seed, False)
                if case.id in by_id:
                    first = by_id[case.id]
                    if first.base:  # the base plan is this grid point: keep its values as requested ones
                        first.requested, first.grid_point, first.sample = case.requested, case.grid_point, case.sample
                        first.run = case.run
                    continue
                by_id[case.id] = case
                out.append(case)
        return out


def generate_cases(campaign: Campaign, db) -> list[Case]:
    """The cases of ``campaign`` against the open substructure database ``db``."""
    from lss_core.campaign.types import stored_spec

    return CaseBuilder(campaign, db.sequence, lambda name: stored_spec(db, name)).cases()
