"""ParamList's give-up rule, driven by hand (pure protocol logic, no sockets).

It gives up on a missing index only after GIVE_UP mission seconds without
progress AND MAX_RETRIES resends since that progress: resends counted over
the whole listing let a starved process (few ticks in GIVE_UP) give up after
two or three requests for the last index (the suite saw it at load 6, 30 %
loss each way: "1 of 18 parameters never came")."""
from __future__ import annotations

from planner.link.param_client import MAX_RETRIES, ParamList, ParamRead, ParamResult, ParamSet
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


def _echo(name: str, value: float):
    """The vehicle's PARAM_VALUE for `name`, decoded from a real frame."""
    msg = MAV.MAVLink_param_value_message(name.encode(), value, MAV.MAV_PARAM_TYPE_REAL32, 3, 1)
    return MAV.MAVLink(None).parse_buffer(msg.pack(ENC))[0]


def _sends_until_answered(txn, lost: int, answer) -> tuple[int, object]:
    """Lose the first `lost` requests' round trips, answer the next one."""
    t, sent = 0.0, len(txn.start(0.0))
    while not txn.done:
        if sent > lost:
            txn.handle(answer, t + 0.01)
            break
        t += 0.5
        sent += len(txn.tick(t))
    return sent, txn.outcome


def test_a_set_and_a_read_outlast_twelve_lost_round_trips():
    # At 30 % loss each way half the round trips fail; twelve in a row come
    # once in 4000 transfers, which a suite run of a dozen of them met.
    for txn in (ParamSet(1, 1, "WP_RADIUS", 17.5), ParamRead(1, 1, "WP_RADIUS")):
        sent, outcome = _sends_until_answered(txn, 12, _echo("WP_RADIUS", 17.5))
        assert outcome.result is ParamResult.SUCCESS, (type(txn).__name__, sent, outcome.detail)
        assert sent == 13


def test_a_set_nobody_answers_still_ends_in_timeout():
    sent, outcome = _sends_until_answered(ParamSet(1, 1, "NO_SUCH_PARAM", 1.0), 10_000, None)
    assert outcome.result is ParamResult.TIMEOUT and sent == MAX_RETRIES + 1
