"""In-process delivery runs in order, never inside the call that queued it, and reaches every reader."""

from lss_ros.intra_process import LocalDelivery


def test_deliveries_run_in_order_and_a_command_queued_while_draining_waits_its_turn():
    local = LocalDelivery()
    seen = []

    def on_measurement(j, data):
        seen.append(("m", j, data))
        local.command(j, b"u" + data)  # a controller answers at once: queued, not run inside this call

    local.measurement_reader = on_measurement
    local.command_reader = lambda i, data: seen.append(("c", i, data))
    local.measurement(1, b"1")
    local.measurement(2, b"2")
    assert seen == []  # measurements wait for the publisher's drain
    local.drain()
    assert seen == [("m", 1, b"1"), ("m", 2, b"2"), ("c", 1, b"u1"), ("c", 2, b"u2")]
    assert local.delivered == 4


def test_a_step_completed_inside_a_drain_does_not_recurse():
    """The plant advances from a command and publishes the next step: the loop stays flat."""
    import inspect

    local = LocalDelivery()
    depths = []
    steps = {"k": 0}

    def plant_on_command(i, data):
        depths.append(len(inspect.stack()))
        if steps["k"] < 50:  # the step is complete: advance and publish the next one
            steps["k"] += 1
            local.measurement(1, b"%d" % steps["k"])
            local.drain()  # a no-op while draining: the outer drain delivers it

    local.measurement_reader = lambda j, data: local.command(j, data)
    local.command_reader = plant_on_command
    local.measurement(1, b"0")
    local.drain()
    assert steps["k"] == 50 and max(depths) == min(depths)


def test_nothing_is_queued_without_a_reader():
    local = LocalDelivery()
    local.measurement(1, b"x")
    local.command(1, b"y")
    local.drain()
    assert local.delivered == 0
