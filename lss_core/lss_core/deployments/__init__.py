"""Deployments: where a run's controllers run, as registered strategies (ROS-free decisions).

A deployment is one module here (or a class under the ``lss.deployments``
entry-point group) holding a :class:`~.base.Deployment` subclass: its name and
how ``lss run --deploy`` writes it, its launch file, which controller hosts
the run has and which substructures each serves, what it starts (controller
processes, host processes, nothing), what ``lss run`` checks before it starts
(processes, DDS participants) and what the manager waits for (hosts that serve
every substructure). :mod:`.registry` finds them by name. The node layer
carries the decisions out: ``sim_node.controller_placement`` starts the
processes and loads the controllers the way the deployment's ``placement``
names; ``lss_cli`` parses ``--deploy`` and runs the launch file.

Built in: :mod:`.process` (a process per controller), :mod:`.composed` (the
whole run in one process), :mod:`.hosts` (``hosts:K`` controller-host
processes), :mod:`.external` (hosts that ``lss host`` started, anywhere) and
:mod:`.none` (no controllers placed: a test starts them itself).
"""
