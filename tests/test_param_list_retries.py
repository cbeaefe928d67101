"""ParamList's give-up rule, driven by hand (pure protocol logic, no sockets).

It gives up on a missing index only after GIVE_UP mission seconds without
progress AND MAX_RETRIES resends since that progress: resends counted over
the whole listing let a starved process (few ticks in GIVE_UP) give up after
two or three requests for the last index (the suite saw it at load 6, 30 %
loss each way: "1 of 18 parameters never came")."""
from __future__ import annotations

from planner.link.param_client import MAX_RETRIES, ParamList, ParamResult
from planner.link.wire import MAV

ENC = MAV.MAVLink(None, srcSystem=1, srcComponent=1)


def value(index: int, count: int = 3):
    """A PARAM_VALUE as the hub hands it up: decoded from a real frame."""
    msg = MAV.MAVLink_param_value_message(f"P{index}".encode(), float(index), MAV.MAV_PARAM_TYPE_REAL32,
                                          count, index)
    return MAV.MAVLink(None).parse_buffer(msg.pack(ENC))[0]


def requests_for(out: list, index: int) -> int:
    return sum(1 for m in out if m.get_type() == "PARAM_REQUEST_READ" and m.param_index == index)


def test_a_listing_with_resends_behind_it_still_asks_max_retries_times_for_its_last_index():
    count = 20
    txn = ParamList(1, 1)
    txn.start(0.0)
    txn.handle(value(0, count), 0.1)
    t = 0.1
    for i in range(1, count - 1):         # a long, lossy listing: two resends before each answer
        for _ in range(2):
            t += 1.0
            txn.tick(t)
        txn.handle(value(i, count), t)
    assert not txn.done
    asked = 0
    while not txn.done:                   # then a starved process: one tick every 2 s
        t += 2.0
        asked += requests_for(txn.tick(t), count - 1)
    assert txn.outcome.result is ParamResult.TIMEOUT
    assert asked >= MAX_RETRIES, f"gave up on the last index after {asked} requests"


def test_the_listing_completes_when_the_last_index_comes():
    txn = ParamList(1, 1)
    txn.start(0.0)
    for i, t in ((0, 0.1), (2, 0.2)):
        txn.handle(value(i), t)
    assert requests_for(txn.tick(5.0), 1) == 1
    txn.handle(value(1), 5.1)
    assert txn.outcome.result is ParamResult.SUCCESS and sorted(txn.outcome.params) == ["P0", "P1", "P2"]
