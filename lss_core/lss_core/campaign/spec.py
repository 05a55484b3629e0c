"""The campaign spec: a YAML file with a root key ``campaign`` (format in docs/campaigns.md).

A campaign names a base plan (a built-in plan or a plan file) and what to vary
in it, each a path into the plan's YAML (:mod:`lss_core.campaign.paths`) with
either a grid (``values`` or a range ``start``/``stop``/``num``; grids combine
as a full factorial) or a distribution (normal, uniform, lognormal, truncated
normal; drawn ``samples`` times from ``seed``). Every error names the file,
field and value (:class:`lss_core.errors.InputError`), as a plan's do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from lss_core import defaults
from lss_core.campaign.paths import PlanPath, parse_path
from lss_core.config_paths import config_dir
from lss_core.errors import InputError
from lss_core.schema import Boolean, Integer, Real, Schema, field_error, validate
from lss_core.yaml_io import read_yaml

#: Distribution kinds and the parameters each needs.
DISTRIBUTIONS = {
    "normal": ("mean", "std"),
    "uniform": ("low", "high"),
    "lognormal": ("mu", "sigma"),
    "truncnormal": ("mean", "std", "low", "high"),
}
#: Significant digits a range's values are rounded to.
RANGE_DIGITS = 12
#: |y| below which a substructure counts as settled (m), for plans without a ``settled`` stage-end rule.
SETTLE_THRESHOLD = 5e-4


def campaigns_dir() -> Path:
    """The built-in campaigns: ``msgs_config/config/campaigns``."""
    return config_dir() / "campaigns"


def builtin_campaign_names() -> list[str]:
    return sorted(p.stem for p in campaigns_dir().glob("*.yaml"))


class _CampaignSchema(Schema):
    list_allowed_keys = True


class GridSchema(_CampaignSchema):
    """``campaign.variations[i].grid``: the values of a full-factorial axis (give ``values`` or a range)."""

    values: list[Any] | None = Field(None, min_length=1, description="the values, any YAML values, -")
    start: Real | None = Field(None, description="range: first value (unit of the field)")
    stop: Real | None = Field(None, description="range: last value, included (unit of the field)")
    num: Integer | None = Field(None, ge=1, description="range: number of values, -")
    spacing: Literal["linear", "log"] = Field(
        "linear", description=f"range: linear or logarithmic spacing (values rounded to {RANGE_DIGITS} digits), -"
    )

    @model_validator(mode="after")
    def _one_form(self) -> GridSchema:
        ranged = (self.start, self.stop, self.num)
        if self.values is not None:
            if any(v is not None for v in ranged):
                raise field_error(("values",), self.values, "give either values or start/stop/num, not both")
        elif any(v is None for v in ranged):
            missing = [k for k, v in zip(("start", "stop", "num"), ranged, strict=True) if v is None]
            raise field_error((missing[0],), None, "a grid needs values, or start, stop and num")
        elif self.spacing == "log" and (self.start <= 0 or self.stop <= 0):
            raise field_error(("start",), self.start, "a log range needs start and stop > 0")
        return self

    def points(self) -> list:
        """The grid's values, in order; a range's as Python floats rounded to :data:`RANGE_DIGITS`
        significant digits (so that a log range from 25 has 50, not 50.00000000000002)."""
        if self.values is not None:
            return list(self.values)
        if self.spacing == "log":
            raw = np.geomspace(self.start, self.stop, self.num)
        else:
            raw = np.linspace(self.start, self.stop, self.num)
        return [float(f"{v:.{RANGE_DIGITS}g}") for v in raw]


class DistributionSchema(_CampaignSchema):
    """``campaign.variations[i].distribution``: the law each sample draws the value from."""

    kind: Literal[tuple(DISTRIBUTIONS)] = Field(
        description="normal (mean, std), uniform (low, high), lognormal (mu, sigma of log), "
        "truncnormal (mean, std, low, high), -"
    )
    mean: Real | None = Field(None, description="normal, truncnormal: mean (unit of the field)")
    std: Real | None = Field(None, gt=0, description="normal, truncnormal: standard deviation (unit of the field)")
    low: Real | None = Field(None, description="uniform, truncnormal: lower bound (unit of the field)")
    high: Real | None = Field(None, description="uniform, truncnormal: upper bound (unit of the field)")
    mu: Real | None = Field(None, description="lognormal: mean of the log, -")
    sigma: Real | None = Field(None, gt=0, description="lognormal: standard deviation of the log, -")

    @model_validator(mode="after")
    def _parameters(self) -> DistributionSchema:
        need = DISTRIBUTIONS[self.kind]
        for name in need:
            if getattr(self, name) is None:
                raise field_error((name,), None, f"a {self.kind} distribution needs {', '.join(need)}")
        for name in ("mean", "std", "low", "high", "mu", "sigma"):
            if name not in need and getattr(self, name) is not None:
                raise field_error((name,), getattr(self, name), f"not a parameter of {self.kind} ({', '.join(need)})")
        if "low" in need and not self.low < self.high:
            raise field_error(("high",), self.high, f"must be above low = {self.low}")
        return self

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws (float64, shape (n,)) from ``rng``, in a fixed order of calls."""
        if self.kind == "normal":
            return rng.normal(self.mean, self.std, n)
        if self.kind == "uniform":
            return rng.uniform(self.low, self.high, n)
        if self.kind == "lognormal":
            return rng.lognormal(self.mu, self.sigma, n)
        from scipy.special import ndtr, ndtri

        # Inverse CDF of the normal restricted to [low, high]: one uniform draw per value, no rejection loop.
        a, b = ndtr((self.low - self.mean) / self.std), ndtr((self.high - self.mean) / self.std)
        x = self.mean + self.std * ndtri(rng.uniform(a, b, n))
        return np.clip(x, self.low, self.high)


class VariationSchema(_CampaignSchema):
    """``campaign.variations[i]``: one path into the plan and its grid or distribution."""

    path: str = Field(
        description="where in the plan: dotted keys and [i] indices (controller.gains.last.kp, loads[0].force, "
        "stage_end.hold); stages[i].<type path> or stages[*].<type path> a substructure instance's material "
        "(stages[*].material.youngs_modulus), -"
    )
    grid: GridSchema | None = Field(None, description="a full-factorial axis, see below")
    distribution: DistributionSchema | None = Field(None, description="a dispersion, see below")
    relative: Boolean = Field(
        False,
        description="the grid value or draw multiplies the base plan's (or type's) value instead of replacing it, -",
    )

    @model_validator(mode="after")
    def _form(self) -> VariationSchema:
        try:
            parsed = parse_path(self.path)
        except ValueError as exc:
            raise field_error(("path",), self.path, str(exc)) from None
        if (self.grid is None) == (self.distribution is None):
            raise field_error(("path",), self.path, "give exactly one of grid and distribution")
        from lss_core.campaign.readback import path_problem

        reason = path_problem(parsed)
        if reason:
            raise field_error(("path",), self.path, reason)
        if parsed.every and self.grid is None and not parsed.is_material:
            raise field_error(("path",), self.path, "stages[*] with a distribution is for material paths only")
        if self.relative and self.grid is not None:
            bad = [v for v in self.grid.points() if isinstance(v, bool) or not isinstance(v, (int, float))]
            if bad:
                raise field_error(("grid", "values"), bad[0], "relative grid values are factors: numbers")
        return self


class MetricsSchema(_CampaignSchema):
    """``campaign.metrics``: settings of the per-case metrics."""

    settle_threshold: Real = Field(
        SETTLE_THRESHOLD,
        gt=0,
        description="|y| below which a stage counts as settled, for plans without a settled stage_end rule "
        "(a settled rule's own threshold and settling times are used otherwise), m",
    )


class CampaignBodySchema(_CampaignSchema):
    """``campaign``: a base plan and the variations of it to run."""

    name: str | None = Field(None, description="campaign name (default: the file name without .yaml), -")
    description: str = Field("", description="one line for listings, -")
    plan: str = Field(description="the base plan: a built-in plan name or a plan file (relative to this file), -")
    method: Literal[defaults.METHODS] = Field(defaults.METHOD, description="mdma or tdma, -")
    samples: Integer | None = Field(None, ge=1, description="draws of the distributions (required with one), -")
    seed: Integer = Field(0, ge=0, description="seed of the draws; each sample's own seed derives from it, -")
    variations: list[VariationSchema] = Field(min_length=1, description="what to vary")
    metrics: MetricsSchema = Field(MetricsSchema(), description="metric settings")

    @model_validator(mode="after")
    def _cross(self) -> CampaignBodySchema:
        dispersed = [i for i, v in enumerate(self.variations) if v.distribution is not None]
        if dispersed and self.samples is None:
            raise field_error(("samples",), None, "required with a distribution: how many draws")
        if not dispersed and self.samples is not None:
            raise field_error(("samples",), self.samples, "only with a distribution (grids give their own cases)")
        seen = {}
        for i, v in enumerate(self.variations):
            key = str(parse_path(v.path))
            if key in seen:
                raise field_error(("variations", i, "path"), v.path, f"already varied by variations[{seen[key]}]")
            seen[key] = i
        return self


class CampaignFileSchema(_CampaignSchema):
    """A campaign file: the root key ``campaign``."""

    campaign: CampaignBodySchema = Field(description="the campaign")


@dataclass(frozen=True)
class Variation:
    """One validated variation: a grid's ``values`` or a ``distribution`` at ``path``."""

    path: PlanPath
    values: tuple | None
    distribution: DistributionSchema | None
    relative: bool
    field: str  # campaign.variations[i], for errors

    @property
    def is_grid(self) -> bool:
        return self.values is not None


@dataclass(frozen=True)
class Campaign:
    """A validated campaign spec; ``plan`` is the base plan's file (resolved), ``source`` the spec's."""

    name: str
    description: str
    plan: Path
    plan_text: str
    method: str
    samples: int | None
    seed: int
    variations: tuple[Variation, ...]
    settle_threshold: float
    source: str

    @property
    def grid(self) -> tuple[Variation, ...]:
        return tuple(v for v in self.variations if v.is_grid)

    @property
    def dispersions(self) -> tuple[Variation, ...]:
        return tuple(v for v in self.variations if not v.is_grid)


def _base_plan_file(text: str, spec_file: Path, src: str) -> Path:
    """The base plan's file: a built-in name, or a path (relative to the spec's directory)."""
    from lss_core.config_paths import plans_dir

    path = Path(text)
    if not path.suffix and path.name == text:
        builtin = plans_dir() / f"{text}.yaml"
        if not builtin.is_file():
            known = ", ".join(sorted(p.stem for p in plans_dir().glob("*.yaml")))
            raise InputError(src, "campaign.plan", text, f"no such built-in plan (built-in: {known}; or a file)")
        return builtin
    if not path.is_absolute():
        path = spec_file.parent / path
    if not path.is_file():
        raise InputError(src, "campaign.plan", text, f"no such plan file ({path})")
    return path


def parse_campaign(data, source) -> Campaign:
    """Validate a campaign mapping (the content of the YAML file ``source``)."""
    src = str(source)
    if not isinstance(data, dict) or "campaign" not in data:
        raise InputError(src, "campaign", None, "the file must have a root key 'campaign'")
    body = validate(CampaignFileSchema, data, src).campaign
    variations = tuple(
        Variation(
            parse_path(v.path),
            tuple(v.grid.points()) if v.grid is not None else None,
            v.distribution,
            v.relative,
            f"campaign.variations[{i}]",
        )
        for i, v in enumerate(body.variations)
    )
    for v in variations:
        for x in v.values or ():
            if isinstance(x, float) and not math.isfinite(x):
                raise InputError(src, f"{v.field}.grid.values", x, "must be finite")
    return Campaign(
        name=body.name if body.name is not None else Path(src).stem,
        description=body.description,
        plan=_base_plan_file(body.plan, Path(src), src),
        plan_text=body.plan,
        method=body.method,
        samples=body.samples,
        seed=body.seed,
        variations=variations,
        settle_threshold=body.metrics.settle_threshold,
        source=src,
    )


def campaign_file(name_or_path) -> Path:
    """The spec file ``name_or_path`` names: a built-in campaign (a bare name) or a file."""
    text = str(name_or_path)
    path = Path(text)
    if not path.suffix and path.name == text:
        builtin = campaigns_dir() / f"{text}.yaml"
        if not builtin.is_file():
            known = ", ".join(builtin_campaign_names()) or "(none)"
            raise InputError("SPEC", "campaign", text, f"no such built-in campaign (built-in: {known}; or a file)")
        return builtin
    if not path.is_file():
        what = "is a directory, not a campaign file" if path.is_dir() else "no such file"
        raise InputError("SPEC", "campaign", text, what)
    return path


def load_campaign(name_or_path) -> Campaign:
    """A built-in campaign by name (``gain_sweep_c10``) or a campaign YAML file."""
    path = campaign_file(name_or_path)
    return parse_campaign(read_yaml(path), str(path))
