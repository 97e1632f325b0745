"""The seats against real runs: `dfav run --external controller` over iceoryx2 shared memory,
and `--remote controller` served over zenoh by the gateway."""

import socket
import time

import pytest
from hover import command_for

import dfav
from dfav import wire


def fly(seat):
    steps = 0
    for state, mode in seat:
        u_c, u_f, sat, err = command_for(state, mode)
        seat.reply(u_c=u_c, u_f=u_f, sat=sat, err=err)
        steps += 1
    return steps


def assert_flown_cleanly(run, steps):
    code, err, report = run.finish()
    assert code == 0, err
    assert report["completed"] and report["steps"] == steps, err
    hygiene = report["reliability"]["input_hygiene"]
    assert hygiene["commands_lost"] == 0 and hygiene["plant_rejected_commands"] == 0, hygiene
    assert report["reliability"]["failsafe"]["steps"] == 0
    return report


def test_no_run_is_run_not_found_within_the_timeout(run_id):
    with pytest.raises(dfav.RunNotFound, match=f"no run {run_id} offers a free controller seat within 0.3 s"):
        dfav.ControllerSeat(run_id, timeout=0.3).__enter__()


def test_the_controller_seat_flies_a_lockstep_run(run_id, start_run):
    run = start_run(run_id, "--external", "controller", "--duration", "1")
    with dfav.ControllerSeat(run_id) as seat:
        assert not seat.realtime
        assert fly(seat) == 1001
    report = assert_flown_cleanly(run, 1001)
    assert report["external_seats"][0]["role"] == "controller"


def test_a_second_claimant_is_seat_taken_and_the_holder_flies_on(run_id, start_run):
    run = start_run(run_id, "--external", "controller", "--duration", "0.5")
    with dfav.ControllerSeat(run_id) as seat:
        with pytest.raises(dfav.SeatTaken):
            dfav.ControllerSeat(run_id, timeout=2).__enter__()
        assert fly(seat) == 501
    assert_flown_cleanly(run, 501)


def test_a_claim_of_another_protocol_is_refused_by_the_run(run_id, start_run):
    run = start_run(run_id, "--external", "controller", "--external-timeout", "3")
    with pytest.raises(dfav.ProtocolMismatch, match=f"the run speaks v{wire.PROTOCOL_VERSION}"):
        dfav.ControllerSeat(run_id, _claim_protocol=wire.PROTOCOL_VERSION + 7).__enter__()
    code, err, _ = run.finish()
    assert code != 0 and "controller" in err, "the seat was never taken: the run does not fly"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_zenoh_seat_flies_a_run_served_over_zenoh(run_id, start_run):
    from conftest import binary

    binary("dfav-gateway")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    run = start_run(run_id, "--remote", "controller", "--zenoh-listen", endpoint, "--duration", "0.5")
    with dfav.ZenohControllerSeat(run_id, connect=endpoint, name="pytest seat") as seat:
        assert fly(seat) == 501
    report = assert_flown_cleanly(run, 501)
    assert report["reliability"]["remote_seat"]["holder"] == "pytest seat"
    # The typed report: reliability.remote_seat (the gateway's seat.json) has the keys of
    # dfav.report.RemoteSeat, and the whole file reads back to the same JSON.
    typed = dfav.load_report(run.out)
    assert dfav.report.report_to_json(typed) == report
    assert typed.reliability.remote_seat.holder == "pytest seat"
    assert typed.reliability.remote_seat.refused_claims == 0


def test_a_zenoh_seat_with_no_sim_side_listening_is_run_not_found_within_the_timeout(run_id):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    t0 = time.monotonic()
    with pytest.raises(dfav.RunNotFound, match=f"{endpoint} did not accept a zenoh session within 0.5 s"):
        dfav.ZenohControllerSeat(run_id, connect=endpoint, timeout=0.5).__enter__()
    assert time.monotonic() - t0 < 10


def test_a_zenoh_seat_needs_an_endpoint(run_id):
    with pytest.raises(ValueError, match="give the sim side's endpoint"):
        dfav.ZenohControllerSeat(run_id, connect=[]).__enter__()


def test_over_zenoh_another_run_id_is_not_found_and_a_second_claimant_is_seat_taken(run_id, start_run):
    from conftest import binary

    binary("dfav-gateway")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    run = start_run(run_id, "--remote", "controller", "--zenoh-listen", endpoint, "--duration", "0.5")
    other = run_id[:-1] + ("x" if run_id[-1] != "x" else "y")
    with pytest.raises(dfav.RunNotFound, match=f"no run {other} answers on dfav/{other}/run at {endpoint} within 2 s"):
        dfav.ZenohControllerSeat(other, connect=endpoint, timeout=2).__enter__()
    with dfav.ZenohControllerSeat(run_id, connect=endpoint, name="the holder") as seat:
        with pytest.raises(dfav.SeatTaken, match="the holder"):
            dfav.ZenohControllerSeat(run_id, connect=endpoint, timeout=5, name="second").__enter__()
        assert fly(seat) == 501
    assert_flown_cleanly(run, 501)
    seat_report = dfav.load_report(run.out).reliability.remote_seat
    assert (seat_report.holder, seat_report.refused_claims) == ("the holder", 1)


def test_the_log_reader_of_no_run_is_run_not_found_within_the_timeout(run_id):
    reader = dfav.LogReader(run_id, timeout=0.3)
    with pytest.raises(dfav.RunNotFound, match=f"no run {run_id} within 0.3 s"):
        next(reader.states())


def test_the_supervisor_seat_of_no_run_is_run_not_found_within_the_timeout(run_id):
    with pytest.raises(dfav.RunNotFound, match=f"no run {run_id} offers a free supervisor seat within 0.3 s"):
        dfav.SupervisorSeat(run_id, timeout=0.3).__enter__()
