"""A node swap on a controller host: the plant reads the control topic again once the host unloads it.

A host sends its controllers' commands in one batch, and the plant reads no
control topic of a substructure the host's batch lists. When controller 3 is
unloaded from its host and another node answers on
/lss/substructure_3/control, the plant must take that node's commands from
then on. Until DDS has matched the plant's new reader with the node's writer
(within 0.2 s here, longer on a loaded machine) the step may wait; at most
once does it wait out the command timeout, as a node swap does in the process
deployment.
"""

import numpy as np
from conftest import node_cmd, ros_env
from system_runs import logs, start_run
from test_distributed_run import C5_SHORT
from waiting import wait_for_exit

from lss_core.auth import KEY_FILE_ENV, Signer
from lss_core.offline import simulate_plan

C5_SWAP = C5_SHORT.replace("t_end: 2.5", "t_end: 20.0")


def _services(domain, key):
    """(list(host) -> [(substructure, unique id)], unload(host, unique id) -> (ok, error)), and a closer."""
    import rclpy
    from lss_msgs.srv import ListControllers, UnloadController
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from lss_ros import message_auth

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("test_operator", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)

    def call(srv, name, request):
        client = node.create_client(srv, name)
        assert client.wait_for_service(timeout_sec=20), f"{name} did not appear"
        future = client.call_async(request)
        ex.spin_until_future_complete(future, timeout_sec=20)
        assert future.result() is not None, f"{name}: no answer"
        return future.result()

    def listed(host):
        service = f"/lss/{host}/list_controllers"
        res = call(ListControllers, service, message_auth.sign(Signer(key), ListControllers.Request(), service))
        assert res.success, res.error_message
        return list(zip(res.substructures, res.unique_ids))

    def unload(host, uid):
        req = message_auth.sign(Signer(key), UnloadController.Request(unique_id=uid), f"/lss/{host}/unload_controller")
        res = call(UnloadController, f"/lss/{host}/unload_controller", req)
        return res.success, res.error_message

    def close():
        node.destroy_node()
        ctx.try_shutdown()

    return listed, unload, close


def test_a_controller_unloaded_from_its_host_is_replaced_by_another_node_without_a_timeout(
    tmp_path, domain, processes, isolated_db
):
    run = start_run(tmp_path, domain, processes, isolated_db, C5_SWAP, "hosts")
    listed, unload, close = _services(domain, run.key)
    try:
        run.collector.wait_for_step(100, timeout=60)
        # The replacement: another node (its own name) that answers for substructure 3 on its control topic.
        env = ros_env(domain, LSS_DATABASE=isolated_db, **{KEY_FILE_ENV: str(tmp_path / "run.key")})
        replacement = processes.start(
            node_cmd("controller_nodes.controller_node", "-r", "__node:=controller_3_swap", "-r", "__ns:=/lss",
                     "-p", "substructure:=3", "-p", f"plan_file:={run.resolved.path}",
                     "-p", f"plan_hash:={run.resolved.sha256}"),
            env,
            tmp_path / "replacement.log",
        )  # fmt: skip
        run.collector.wait_for(
            lambda: "controller for substructure 3" in (tmp_path / "replacement.log").read_text(),
            30,
            "the replacement controller's start",
        )
        seen = run.collector.latest_step()
        run.collector.wait_for_step(seen + 50, timeout=30)  # it has matched and answers (the plant ignores it)
        hosted = dict(listed("controller_host_1"))
        assert 3 in hosted, hosted
        ok, error = unload("controller_host_1", hosted[3])
        assert ok, error
        assert 3 not in dict(listed("controller_host_1"))
        swapped_at = run.collector.latest_step()
        codes = wait_for_exit(run.procs, 120, "the run's exit", detail=lambda: logs(tmp_path))
        assert codes == [0, 0], logs(tmp_path)
        run.collector.wait_for_run_end(tmp_path / "summary.json")
    finally:
        close()
        run.collector.close()
    replacement.terminate()
    text = logs(tmp_path)
    timeouts = [line for line in text.splitlines() if "no command from controller" in line]
    assert all("controller 3 " in line for line in timeouts) and len(timeouts) <= 1, timeouts
    print(f"controller 3 swapped at step {swapped_at} of {run.plan.n_steps}; {timeouts or 'no timeout'}")
    assert swapped_at < run.plan.n_steps - 300  # the replacement answered the rest of the run alone
    col = run.collector
    # Up to the swap the run is the offline loop's; from a little after it, the U the plant applies to
    # substructure 3 is the replacement's command (the hosted controller is gone).
    offline = simulate_plan(run.plan, run.db.load_model)
    scale_y, scale_u = np.nanmax(np.abs(offline.y)), np.nanmax(np.abs(offline.u))
    for k in range(100):
        for i in range(5):
            assert abs(col.measurements[(k, i + 1)][1] - offline.y[k, i]) <= 1e-9 * scale_y, (k, i)
            assert abs(col.commands[(k, i + 1)][0] - offline.u[k, i]) <= 1e-9 * scale_u, (k, i)
    after = range(swapped_at + 200, run.plan.n_steps)
    assert all(col.applied[k + 1][2] == col.commands[(k, 3)][0] for k in after)
