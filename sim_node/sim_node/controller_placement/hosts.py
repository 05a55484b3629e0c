"""``host`` placement: each controller loaded into a controller host, through the host's ``load_controller``.

The hosts are those the deployment names before the run (the run's
container; host processes this node starts, one after the other) or, when it
discovers them, those that announce themselves, signed, on
``/lss/controller_hosts`` (``lss host``, on any machine; the run waits up
to ``host_wait`` wall s until every substructure has one). A load that gets
no answer within :data:`LOAD_RETRY` is sent again; a host that exits or
restarts has its controllers loaded again.

An announcement is signed with the key file's key, bound to no run (a host
learns its run from its first load), so a recorder of an earlier run with the
same key can replay that run's announcements. An authentic announcement is
therefore taken only once the host it names answers this run's signed
``list_controllers`` request (a fresh nonce; :func:`lss_ros.message_auth.list_answer`)
naming the announcement's incarnation: a replayed announcement names a host
that no longer answers, or an incarnation the live host does not have, and is
ignored (said once per host and incarnation).
"""

from __future__ import annotations

import sys
import time

from lss_msgs.msg import ControllerHostAnnouncement
from lss_msgs.srv import ListControllers, LoadController

from lss_core.lockstep.host_ranges import format_ranges
from lss_core.lockstep.host_registry import HostRegistry
from lss_ros import message_auth, ros_graph
from lss_ros.authentic_reader import AuthenticReader, message_check
from sim_node.controller_placement.base import Placement

#: Wall s after which a load request that got no answer is first sent again (a request sent just as the
#: host's service matched can be lost; a host answers a repeated load with the node it already has). Each
#: further resend of the same load waits twice as long, up to :data:`LOAD_RETRY_MAX`: a host that creates
#: hundreds of nodes answers late, not never, and a fixed 0.5 s resent each of N = 300 loads 58 times (16,549
#: requests, one log line each, most of the manager's CPU at start-up).
LOAD_RETRY = 0.5
LOAD_RETRY_MAX = 8.0
#: Loads in flight to one host at a time (each answered one lets the next go): a host answers at once and
#: creates the nodes later, so a window keeps it busy without a burst of hundreds of unanswered requests.
LOADS_IN_FLIGHT = 50
#: Wall s between two looks at the graph for controllers that came up, while the run waits for them.
UP_LOOK_PERIOD = 0.05
#: Wall s between two log lines about loads sent again (one line for all of them, not one per load).
RETRY_LOG_EVERY = 5.0
#: Wall s after which a host's list_controllers request that got no authentic answer is sent again.
CHALLENGE_RETRY = 1.0
#: Announced (host, incarnation) pairs waiting for their host's answer at most (each is authentic: only
#: holders of the key made them; more are ignored until some are answered).
MAX_PENDING_ANNOUNCEMENTS = 1000


class ControllerHosts(Placement):
    """Loads each substructure's controller into the host that serves it (``processes``: the started hosts)."""

    def __init__(self, manager, deployment) -> None:
        super().__init__(manager, deployment)
        m = manager
        self.host_of: dict[int, int] = {}  # substructure -> host number (1-based; 0: the composed container)
        self.host_names: dict[int, str] = {}
        self.host_ranges: dict[int, str] = {}  # of the hosts this node starts or that announced themselves
        self.load_clients: dict[int, object] = {}
        self.load_queue: list[int] = []  # substructures whose controller is to be loaded
        self.loads_in_flight: dict[int, float] = {}  # substructure -> wall time the request was sent
        self.loaded: dict[int, int] = {}  # substructure -> unique id in its host
        self.load_attempts: dict[int, int] = {}  # substructure -> requests sent for its pending load
        self.resent: set[int] = set()  # loads sent again since the last log line about them
        self.resent_total = 0
        self.resent_logged_at = -float("inf")
        self.loaded_unsaid: dict[int, list[int]] = {}  # host -> substructures loaded since the last line
        self.loaded_said_at = -float("inf")
        self.incarnations: dict[str, int] = {}  # host node -> the incarnation its announcement named
        self._up_next = 1  # the first substructure whose controller was not seen up yet (controllers_up)
        self._up_looked_at = -float("inf")
        n = len(m.plan.stages)
        for host in deployment.controller_hosts(n):
            if host.kind == "container":
                self.host_names[host.number] = ros_graph.CONTROLLER_CONTAINER_NODE
            else:
                self.host_names[host.number] = ros_graph.controller_host_node_name(host.number)
                self.host_ranges[host.number] = format_ranges(host.substructures)
            self.host_of.update(dict.fromkeys(host.substructures, host.number))
        if deployment.discovers_hosts:
            self.registry = HostRegistry(n)
            self.announcements: list = []  # authentic announcements not yet acted on (by tick)
            self.requested: set[int] = set()  # substructures whose controller was asked for
            #: (host node, incarnation) -> its authentic announcement, until the host's answer names it.
            self.pending: dict[tuple[str, int], object] = {}
            self.challenged: dict[tuple[str, int], float] = {}  # -> wall s its list request was sent
            self.list_clients: dict[str, object] = {}  # host node -> its list_controllers client
            #: (host node, incarnation) pairs its live host did not confirm (replayed), with what it answered.
            self.stale: dict[tuple[str, int], str] = {}
            self.confirmed: set[tuple[str, int]] = set()
            # A forged announcement is dropped, never kept in a real one's place, and logged once per 10 s.
            self.reader = AuthenticReader(
                m,
                ControllerHostAnnouncement,
                ros_graph.CONTROLLER_HOSTS_TOPIC,
                m.qos["controller_hosts_reader"],
                message_check(m.signer, ControllerHostAnnouncement),
                self.announcements.append,
                "controller-host announcement",
                on_refused=self._refused,
            )
        for h, name in self.host_names.items():
            self.load_clients[h] = m.create_client(
                LoadController, ros_graph.load_controller_service(name), qos_profile=m.qos["load_service"]
            )
        self.hosts_to_start = sorted(self.host_ranges) if m.plan.controller.enabled else []
        self._start_next_host()

    def controllers_up(self, n: int) -> bool:
        """Whether controllers 1..n each publish on their control topic (the node is created, not just loaded).

        Looked at one topic after the other, at most every :data:`UP_LOOK_PERIOD` s: O(1) graph queries a
        tick while waiting, O(n) in all."""
        if not self.manager.plan.controller.enabled:
            return True
        now = time.monotonic()
        if self._up_next > n:
            return True
        if now - self._up_looked_at < UP_LOOK_PERIOD:
            return False
        self._up_looked_at = now
        node = self.manager
        while self._up_next <= n and node.count_publishers(ros_graph.control_topic(self._up_next)):
            self._up_next += 1
            self.last_up_at = now
        return self._up_next > n

    def start(self, i: int) -> None:
        if not self.manager.plan.controller.enabled:
            return
        if self.deployment.discovers_hosts:
            self.requested.add(i)
        self.load_queue.append(i)  # sent by _send_ready_loads once the host's service is up
        self._send_ready_loads()

    def tick(self) -> None:
        if self.deployment.discovers_hosts:
            self._take_announcements()
        self._check_hosts()
        self._start_next_host()
        self._send_ready_loads()
        if self.loaded_unsaid and time.monotonic() - self.loaded_said_at >= 1.0:
            self._say_loaded()

    def _say_loaded(self) -> None:
        """One line per host for the controllers loaded since the last one (at most one a second): a line per
        controller was 1,500 of a km1000 run's 2,523 lines with a respawned host."""
        for h, done in sorted(self.loaded_unsaid.items()):
            self.manager.get_logger().info(
                f"controller{'s' if len(done) > 1 else ''} {format_ranges(sorted(done))} loaded into "
                f"{self.host_names[h]} ({len(self.loaded)} loaded in all)"
            )
        self.loaded_unsaid.clear()
        self.loaded_said_at = time.monotonic()

    def summary(self) -> dict:
        suffix = f":{len(self.host_ranges)}" if self.host_ranges else ""
        return {
            "deploy": self.deployment.name + suffix,
            "controller_hosts": {self.host_names[h]: r for h, r in sorted(self.host_ranges.items())},
        }

    # -- hosts that announce themselves (lss host, on this machine or another) -------------------
    def _refused(self, n: int) -> None:
        self.manager.refused["controller-host announcements"] += n

    def _take_announcements(self) -> None:
        """Announcements the hosts confirmed taken; each new one's host asked to confirm it (in the timer)."""
        m = self.manager
        while self.announcements:
            msg = self.announcements.pop(0)
            key = (str(msg.node), int(msg.incarnation))
            if not m.signer.enabled or key in self.confirmed:
                self._announced(msg)
            elif key not in self.stale and key not in self.pending and len(self.pending) < MAX_PENDING_ANNOUNCEMENTS:
                self.pending[key] = msg
        now = time.monotonic()
        for key in list(self.pending):
            if now - self.challenged.get(key, -float("inf")) >= CHALLENGE_RETRY:
                self._challenge(key, now)

    def _challenge(self, key: tuple[str, int], now: float) -> None:
        """Ask the host ``key[0]`` whether it is incarnation ``key[1]`` (a signed, fresh list_controllers)."""
        node, incarnation = key
        m = self.manager
        client = self.list_clients.get(node)
        if client is None:
            client = self.list_clients[node] = m.create_client(
                ListControllers, f"{node}/list_controllers", qos_profile=m.qos["load_service"]
            )
        if not client.service_is_ready():
            return  # a host that is not there (a replayed announcement) or still starting: tried next tick
        self.challenged[key] = now
        service = f"{node}/list_controllers"
        request = message_auth.sign(m.signer, ListControllers.Request(incarnation=incarnation), service)
        message_auth.call_async(
            m.signer, client, request, service, logger=m.get_logger(), on_forged=m.forged_answer
        ).add_done_callback(lambda fut, key=key: self._answered(key, fut))

    def _answered(self, key: tuple[str, int], future) -> None:
        """The host's authentic answer to the list request for ``key``: its announcement taken, or ignored."""
        msg = self.pending.get(key)
        res = future.result() if future.done() and not future.cancelled() else None
        if msg is None or res is None:
            return
        node, incarnation = key
        log = self.manager.get_logger()
        if res.success and int(res.incarnation) == incarnation:
            del self.pending[key]
            self.confirmed.add(key)
            self._announced(msg)
            return
        if int(res.incarnation) != incarnation:
            why = f"the host answers as incarnation {int(res.incarnation)} (an earlier run's announcement, replayed?)"
        else:
            why = f"the host refused: {res.error_message}"
        del self.pending[key]
        self.stale[key] = why
        log.warning(f"ignored the announcement of controller host {node} (incarnation {incarnation}): {why}")

    def _announced(self, msg) -> None:
        """An announcement taken (its host confirmed it): the substructures it serves are loaded into it."""
        log = self.manager.get_logger()
        event = self.registry.announce(msg.node, msg.served, msg.incarnation)
        self.incarnations[msg.node] = int(msg.incarnation)
        if event.repeated:
            return
        h = next((k for k, name in self.host_names.items() if name == msg.node), None)
        if h is None:
            h = len(self.host_names) + 1
            self.host_names[h] = msg.node  # a fully qualified name: load_controller_service keeps it
            self.load_clients[h] = self.manager.create_client(
                LoadController, f"{msg.node}/load_controller", qos_profile=self.manager.qos["load_service"]
            )
        for i in event.assigned:
            self.host_of[i] = h
        self.host_ranges[h] = format_ranges(self.registry.hosts()[msg.node]) or "-"
        verb = "restarted, serves" if event.restarted else "serves"
        log.info(f"controller host {msg.node} {verb} {self.host_ranges[h]}")
        for i, owner in event.taken:
            log.warning(f"{msg.node} also announces substructure {i}, which {owner} serves")
        if event.restarted:
            again = [i for i in event.assigned if i in self.requested]
            for i in again:
                self.loaded.pop(i, None)
                self.loads_in_flight.pop(i, None)
                self.load_attempts.pop(i, None)
                if i not in self.load_queue:
                    self.load_queue.append(i)
            if again:
                log.warning(f"loading controllers {format_ranges(again)} into {msg.node} again")

    def ready(self) -> bool:
        """Whether every substructure has a host; False while waiting, and the run ends after ``host_wait``."""
        m = self.manager
        if not self.deployment.discovers_hosts or not m.plan.controller.enabled:
            return True
        unserved = self.registry.unserved()
        if not unserved:
            return True
        waited = time.monotonic() - m.t0_wall
        if waited > m.p["host_wait"]:
            seen = ", ".join(f"{h} serves {format_ranges(s) or 'nothing'}" for h, s in self.registry.hosts().items())
            unconfirmed = sorted({node for node, _ in self.pending} | {node for node, _ in self.stale})
            also = (
                f"; announced but not confirmed by a live host (no answer to this run, or another incarnation): "
                f"{', '.join(unconfirmed)}"
                if unconfirmed
                else ""
            )
            m.startup_failed(
                f"no controller host serves substructure {format_ranges(unserved)} after {waited:.1f} s "
                f"(host_wait {m.p['host_wait']:g} s; hosts seen: {seen or 'none'}{also})"
            )
        return False

    # -- host processes this node starts --------------------------------------------------------
    def _start_next_host(self) -> None:
        """Start the hosts one after the other, each once the previous one serves: processes that start at
        the same instant were seen to miss one another's discovery for seconds (a test's reader then got no
        message from some writers of a short run)."""
        if self.hosts_to_start and all(self.load_clients[h].service_is_ready() for h in self.processes):
            self._start_host(self.hosts_to_start.pop(0))

    def _start_host(self, h: int) -> None:
        args = ["--ros-args", "-r", f"__node:={self.host_names[h]}", "-r", f"__ns:={ros_graph.NAMESPACE}"]
        command = [
            sys.executable,
            "-m",
            "controller_nodes.host",
            *args,
            "-p",
            f"substructures:='{self.host_ranges[h]}'",
        ]
        child = self.spawn(h, command, f"{self.host_names[h]}.log")
        self.manager.get_logger().info(
            f"started controller host {h} for substructures {self.host_ranges[h]} (pid {child.pid})"
        )

    def _check_hosts(self) -> None:
        """A host process that exited loses its controllers; with ``respawn`` it is started again and reloaded."""
        for h, child in list(self.processes.items()):
            code = child.poll()
            if code is None:
                continue
            lost = sorted(i for i in self.loaded if self.host_of[i] == h)
            self.manager.get_logger().warning(
                f"controller host {h} exited with code {code}: controllers {format_ranges(lost) or 'none'} lost"
            )
            del self.processes[h]
            for i in lost:
                del self.loaded[i]
            if self.manager.p["respawn"] and not self.manager.finished:
                self._start_host(h)
                for i in lost:
                    self.load_attempts.pop(i, None)
                self.load_queue.extend(i for i in lost if i not in self.load_queue)

    # -- loads --------------------------------------------------------------------------------
    def _load_request(self, i: int):
        req = LoadController.Request(node_name=ros_graph.controller_node_name(i), node_namespace=ros_graph.NAMESPACE)
        req.parameters = [p.to_parameter_msg() for p in self.controller_parameters(i)]
        req.incarnation = self.incarnations.get(self.host_names[self.host_of[i]], 0)
        return message_auth.sign(self.manager.signer, req, self.load_clients[self.host_of[i]].service_name)

    def _send_ready_loads(self) -> None:
        if not self.loads_in_flight and not self.load_queue:
            return  # every load answered (the run steps): nothing to look at, no service_is_ready per tick
        now = time.monotonic()
        log = self.manager.get_logger()
        for i, sent in list(self.loads_in_flight.items()):
            if now - sent > self.retry_after(i) and i not in self.load_queue:
                del self.loads_in_flight[i]
                self.load_queue.append(i)
                self.resent.add(i)
                self.resent_total += 1
        if self.resent and now - self.resent_logged_at >= RETRY_LOG_EVERY:
            log.warning(
                f"no answer yet to the load of controllers {format_ranges(sorted(self.resent))}: sent again "
                f"(waiting {LOAD_RETRY:g} s, then twice as long each time, up to {LOAD_RETRY_MAX:g} s; "
                f"{self.resent_total} loads sent again in all)"
            )
            self.resent.clear()
            self.resent_logged_at = now
        in_flight: dict[int, int] = {}
        for i in self.loads_in_flight:
            in_flight[self.host_of.get(i, 0)] = in_flight.get(self.host_of.get(i, 0), 0) + 1
        for i in list(self.load_queue):
            if i not in self.host_of:
                continue  # discovered hosts: none announced it yet
            h = self.host_of[i]
            if in_flight.get(h, 0) >= LOADS_IN_FLIGHT:
                continue  # the host has enough to do: more requests would only wait, unanswered, and be resent
            client = self.load_clients[h]
            if not client.service_is_ready():
                continue  # a host still starting: the next tick tries again
            in_flight[h] = in_flight.get(h, 0) + 1
            self.load_queue.remove(i)
            self.loads_in_flight[i] = now
            self.load_attempts[i] = self.load_attempts.get(i, 0) + 1
            m = self.manager
            message_auth.call_async(
                m.signer, client, self._load_request(i), logger=m.get_logger(), on_forged=m.forged_answer
            ).add_done_callback(lambda fut, i=i: self._loaded(i, fut))

    def retry_after(self, i: int) -> float:
        """Wall s to wait for the answer to the pending load of controller ``i`` before sending it again."""
        return min(LOAD_RETRY * 2.0 ** max(self.load_attempts.get(i, 1) - 1, 0), LOAD_RETRY_MAX)

    def _loaded(self, i: int, future) -> None:
        if i in self.loaded:
            # The answer to a repeated request: that request is answered too. (Left in flight, it was sent
            # again after each back-off for the whole run: 730 loads while km1000 stepped, and a
            # service_is_ready per queued load and tick.)
            self.loads_in_flight.pop(i, None)
            self.load_attempts.pop(i, None)
            return
        self.loads_in_flight.pop(i, None)
        self.load_attempts.pop(i, None)
        res = future.result()
        if res is not None and res.success:
            self.loaded[i] = int(res.unique_id)
            self.loaded_unsaid.setdefault(self.host_of[i], []).append(i)
        else:
            why = res.error_message if res is not None else "no response"
            self.manager.get_logger().error(f"controller {i} could not be loaded: {why}")
