"""The recorder's ledger of step numbers says which messages of the run's streams it missed (issue 22 item 5)."""

from __future__ import annotations

from lss_bag.gaps import StepLedger, parse_report, report_yaml

CONTROL_3 = "/lss/substructure_3/control"
MEAS_2 = "/lss/substructure_2/measurement"
STEP = "/lss/plant/step"


def _plant(ledger, steps, stage=5):
    for k in steps:
        ledger.observe_plant_step(k, stage)
        ledger.observe(STEP, k)


def test_a_complete_stream_misses_nothing():
    ledger = StepLedger()
    _plant(ledger, range(100))
    for k in range(100):
        ledger.observe(CONTROL_3, k)
    assert ledger.report() == []


def test_steps_missing_inside_are_counted_and_named():
    ledger = StepLedger()
    _plant(ledger, range(100))
    for k in [*range(20), *range(30, 100)]:
        ledger.observe(MEAS_2, k)
    (gap,) = ledger.report()
    assert (gap.topic, gap.missing, gap.before_first, gap.ranges) == (MEAS_2, 10, 0, ((20, 29),))
    assert "10 of 100 messages missing" in gap.describe() and "20-29" in gap.describe()


def test_a_stream_taken_late_misses_the_steps_before_its_first_message():
    """The issue's case: 345 of 1000 commands, the first 655 gone before the recorder took any."""
    ledger = StepLedger()
    _plant(ledger, range(1000))
    for k in range(655, 1000):
        ledger.observe(CONTROL_3, k)
    (gap,) = ledger.report()
    assert (gap.missing, gap.before_first, gap.received) == (655, 655, 345)
    assert gap.maybe_unsent  # a command can also be one a lost controller never sent
    assert "655 of 1000" in gap.describe()


def test_a_substructure_attached_later_is_expected_from_its_attachment():
    ledger = StepLedger()
    for k in range(200):
        ledger.observe_plant_step(k, 1 if k < 120 else 2)
    for k in range(120, 200):
        ledger.observe(MEAS_2, k)
    assert ledger.report() == []


def test_a_control_stride_is_no_gap_and_a_skipped_control_step_is():
    ledger = StepLedger()
    _plant(ledger, range(100))
    for k in range(0, 100, 4):
        ledger.observe(CONTROL_3, k)
    assert ledger.report() == []
    for k in range(0, 100, 4):
        if k != 40:
            ledger.observe("/lss/substructure_4/control", k)
    (gap,) = ledger.report()
    assert gap.missing == 1 and gap.stride == 4 and gap.ranges == ((37, 43),)


def test_replays_and_duplicates_count_once():
    ledger = StepLedger()
    _plant(ledger, range(50))
    for k in [*range(50), *range(10, 50)]:  # a respawned writer's replay
        ledger.observe(CONTROL_3, k)
    assert ledger.report() == []


def test_without_plant_steps_only_the_inside_counts():
    ledger = StepLedger()
    for k in [*range(500, 510), *range(520, 530)]:
        ledger.observe(CONTROL_3, k)
    (gap,) = ledger.report()
    assert gap.missing == 10 and gap.before_first == 0


def test_the_report_reads_back():
    ledger = StepLedger()
    _plant(ledger, range(10))
    for k in (5, 6, 9):  # stride 1: steps 0-4, 7 and 8 missing
        ledger.observe(CONTROL_3, k)
    rows = parse_report(report_yaml(ledger.report()))
    assert rows[0]["topic"] == CONTROL_3 and rows[0]["missing"] == 7 and "missing" in rows[0]["text"]
    assert parse_report("") == [] and parse_report(":::") == []
