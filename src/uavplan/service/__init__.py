"""The on-drone planning service (the paper's Algorithm 1): applications submit deliveries
over HTTP, the service plans each sortie with :func:`uavplan.solve`, uploads it to the
autopilot over MAVLink and follows it to the last stop.

Modules: :mod:`~uavplan.service.config` (the TOML file), :mod:`~uavplan.service.tokens`
(application tokens), :mod:`~uavplan.service.journal` (SQLite), :mod:`~uavplan.service.api`
(HTTP), :mod:`~uavplan.service.sortie` (load choice and planning),
:mod:`~uavplan.service.planner` (the loop) with its steps :mod:`~uavplan.service.dispatch`
(plan a batch, take off), :mod:`~uavplan.service.tracking` (follow the mission) and
:mod:`~uavplan.service.replan` (plan the remainder in flight) on :mod:`~uavplan.service.state`,
:mod:`~uavplan.service.in_flight` (the sortie in the air), :mod:`~uavplan.service.vehicle`
(what the loop needs from an autopilot link), :mod:`~uavplan.service.link` (MAVLink),
:mod:`~uavplan.service.sim` (the simulated vehicle), :mod:`~uavplan.service.page` (the
operator's page), :mod:`~uavplan.service.runner` (starting it all).

Needs the ``service`` extra: ``pip install 'uavplan[service]'``.
"""
