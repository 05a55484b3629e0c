"""When does a stage end? A fixed duration, or "settled" (docs/model.md case C5 style).

The rule is evaluated once per step on the sampled outputs; the offline
loop and the assembly-manager node use the same object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from lss_core.schema import Real, Schema

RULES = ("duration", "settled")


@dataclass(frozen=True)
class StageEndRule:
    """The rule that ends a stage.

    Attributes
    ----------
    rule : "duration" or "settled"
    duration : float, s
        For "duration": the stage lasts this long.
    threshold : float, m
        For "settled": every |y_i| must stay below this ...
    hold : float, s
        ... for this long, ...
    min_duration, max_duration : float, s
        ... but the stage lasts at least ``min_duration`` and at most
        ``max_duration`` (then it ends unsettled).
    """

    rule: str = "duration"
    duration: float = 30.0
    threshold: float = 5e-4
    hold: float = 2.0
    min_duration: float = 0.0
    max_duration: float = 120.0


# -- the schema of a plan's ``stage_end`` mapping ------------------------------------


class _RuleSchema(Schema):
    list_allowed_keys = True


class DurationRuleSchema(_RuleSchema):
    """``stage_end: {rule: duration, duration: s}``: every stage lasts the same time."""

    rule: Literal["duration"] = Field(description="the stage lasts a fixed time")
    duration: Real = Field(StageEndRule.duration, gt=0, description="length of every stage, s")

    def rule_object(self) -> StageEndRule:
        return StageEndRule(rule="duration", duration=self.duration)


class SettledRuleSchema(_RuleSchema):
    """``stage_end: {rule: settled, ...}``: a stage ends once every |y_i| stayed small long enough."""

    rule: Literal["settled"] = Field(description="the stage ends when the structure has settled")
    threshold: Real = Field(StageEndRule.threshold, gt=0, description="every |y_i| must stay below this, m")
    hold: Real = Field(StageEndRule.hold, gt=0, description="... for this long, s")
    min_duration: Real = Field(StageEndRule.min_duration, ge=0, description="shortest stage, s")
    max_duration: Real = Field(StageEndRule.max_duration, gt=0, description="longest stage (it then ends unsettled), s")

    def rule_object(self) -> StageEndRule:
        return StageEndRule(
            rule="settled",
            threshold=self.threshold,
            hold=self.hold,
            min_duration=self.min_duration,
            max_duration=self.max_duration,
        )


#: A plan's ``stage_end`` mapping: one of the rules, chosen by its ``rule`` key.
StageEndSchema = Annotated[DurationRuleSchema | SettledRuleSchema, Field(discriminator="rule")]


class StageClock:
    """Tracks one stage against a :class:`StageEndRule`.

    Call :meth:`update` every step with the time and the present
    substructures' y (m); it returns True once the stage is over.
    ``settled_at`` is the time |y| last went (and stayed) below the
    threshold, or None.
    """

    def __init__(self, rule: StageEndRule, started_at: float) -> None:
        self.rule = rule
        self.started_at = float(started_at)
        self.settled_since: float | None = None
        self.ended_settled = False

    def update(self, t: float, y: np.ndarray) -> bool:
        r = self.rule
        elapsed = t - self.started_at
        if r.rule == "duration":
            return elapsed >= r.duration - 1e-9 * max(1.0, r.duration)
        quiet = bool(np.all(np.abs(y) < r.threshold))
        if not quiet:
            self.settled_since = None
        elif self.settled_since is None:
            self.settled_since = t
        if (
            self.settled_since is not None
            and t - self.settled_since >= r.hold - 1e-9
            and elapsed >= r.min_duration - 1e-9
        ):
            self.ended_settled = True
            return True
        return elapsed >= r.max_duration - 1e-9

    @property
    def settling_time(self) -> float:
        """Time from the stage start to settling (s), NaN if it did not settle."""
        if not self.ended_settled or self.settled_since is None:
            return math.nan
        return self.settled_since - self.started_at
