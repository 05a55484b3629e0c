"""A request to the plant that is asked again, with a new nonce, until its authentic answer comes.

A request can be lost without a word: ``client.service_is_ready()`` is true once any server of the
name has matched (a rogue's among them), and a request sent before the plant's own server matched
reaches only the others (seen: the manager's first append went to a rogue server only, which
answered unsigned, and the run waited for the plant's answer for 300 s). The plant's services take a
repeat as the request it repeats (``append_substructure`` names the stage it makes; ``control
start`` answers "already started"), so asking again is safe. The waits between asks double from
:data:`FIRST_WAIT` to :data:`LONGEST_WAIT` (a busy plant is not flooded with repeats), and the first
repeat is logged once.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from lss_ros import message_auth

#: Wall s without an authentic answer before the request is asked again (then doubled).
FIRST_WAIT = 1.0
#: The longest wall s between two asks.
LONGEST_WAIT = 8.0


class ResentRequest:
    """``make()`` (a new signed request each call) sent through ``client`` until an authentic answer.

    ``on_answer(response)`` is called once, with the first authentic answer to any of the asks;
    ``what`` names the request in the log line of the first repeat; :meth:`tick` asks again when due;
    ``on_forged()`` is called for each answer dropped as not the run's (:func:`lss_ros.message_auth.call_async`).
    """

    def __init__(
        self,
        node,
        client,
        make: Callable[[], object],
        on_answer: Callable[[object], None],
        what: str,
        clock=time.monotonic,
        first_wait: float = FIRST_WAIT,
        longest_wait: float = LONGEST_WAIT,
        on_forged: Callable[[], None] | None = None,
    ) -> None:
        self.node, self.client, self.make, self.on_answer, self.what = node, client, make, on_answer, what
        self.clock, self.on_forged = clock, on_forged
        self.wait, self.longest_wait = float(first_wait), float(longest_wait)
        #: Requests sent so far.
        self.asked = 0
        self.answered = False
        self._due = 0.0
        self._futures: list = []  # the asks' futures, cancelled once one is answered (rclpy forgets them then)
        self._ask()

    def _ask(self) -> None:
        self.asked += 1
        if self.asked > 1:
            self.wait = min(2.0 * self.wait, self.longest_wait)
        self._due = self.clock() + self.wait
        future = message_auth.call_async(
            self.node.signer, self.client, self.make(), logger=self.node.get_logger(), on_forged=self.on_forged
        )
        self._futures.append(future)
        future.add_done_callback(self._done)

    def _done(self, future) -> None:
        if self.answered or future.cancelled():
            return
        response = future.result()
        if response is None:
            return
        self.answered = True
        for other in self._futures:
            if other is not future:
                other.cancel()
        self._futures = []
        self.on_answer(response)

    def tick(self) -> None:
        """Ask again if no authentic answer came in time."""
        if self.answered or self.clock() < self._due:
            return
        if self.asked == 1:
            self.node.get_logger().warning(
                f"no answer to {self.what} after {self.wait:g} s: asked again (a request sent before the "
                "plant's server matched is lost; the plant takes a repeat as the same request)"
            )
        self._ask()
