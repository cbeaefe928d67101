"""`python -m planner check URL`: a MAVLink conformance checker for one vehicle.

Built on the planner's own protocol clients (planner.link): the same
transports as `planner run --connect`, the hub, the mission and command
clients. One module per microservice group (heartbeat, version, telemetry,
mission, command, params, flight); `runner` orders them and guarantees the
vehicle is left as it was found; `report` prints PASS/FAIL/SKIP with evidence.
"""
