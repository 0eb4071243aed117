"""The search's lanes: the same plan for any number of jobs, merged by a total order."""

import json
import math
import os
import signal
import sys
import threading
import time
from functools import partial
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import sgmo.evaluation as evaluation
import sgmo.lanes as lanes
import sgmo.planner as planner
import sgmo.stops as stops
from sgmo.effort import SafetyClock, iterations
from sgmo.lanes import LANES, Beside, merge, run_lanes
from sgmo.planner import PlanOptions, plan_object_set
from sgmo.search import LANE_STARTS, ArrangementSearch
from sgmo.sets import builtin_set

from .verify import without_timings


def _pid(task: int) -> tuple[int, int]:
    return task, os.getpid()


def test_run_lanes_keeps_lane_order_in_a_pool_and_here():
    here = os.getpid()
    pooled = run_lanes(_pid, list(range(12)), jobs=2)
    assert [t for t, _ in pooled] == list(range(12))
    assert all(pid != here for _, pid in pooled)  # in the workers
    assert run_lanes(_pid, [0, 1, 2], jobs=1) == [(t, here) for t in range(3)]


def test_one_lane_for_each_way_a_search_starts():
    # LANES is a number of its own so that the CLI names it without importing the search
    assert len(LANE_STARTS) == LANES


def test_merge_takes_the_least_key_then_the_lowest_lane():
    tight7 = (False, 7.0, -0.5, 100.0)
    tight6 = (False, 6.0, -0.1, 900.0)
    loose5 = (True, 5.0, -0.9, 50.0)  # beyond the play limit: loses to any tight plan
    assert merge([(0, tight7, "a"), (2, tight6, "b"), (1, loose5, "c")]) == (2, "b")
    # equal keys: the lowest lane, whatever the order they come in
    assert merge([(3, tight6, "d"), (1, tight6, "e"), (2, tight6, "f")]) == (1, "e")
    # fewer pins first, then better quality, then a smaller footprint
    assert merge([(0, (False, 6.0, -0.1, 10.0), "g"), (1, (False, 6.0, -0.2, 99.0), "h"),
                  (2, (False, 6.0, -0.2, 98.0), "i")]) == (2, "i")
    with pytest.raises(ValueError):
        merge([])


def _one_and_two(name: str, budget: int):
    s, opts = builtin_set(name), PlanOptions(budget=budget, max_play=math.inf)
    one = plan_object_set(s, options=opts, jobs=1)
    two = plan_object_set(s, options=opts, jobs=2)
    assert one.search.lanes == LANES  # the lanes ran, in a pool with two jobs
    assert without_timings(one.to_dict()) == without_timings(two.to_dict())
    return one


def test_one_or_two_jobs_give_the_same_plan():
    _one_and_two("5-triangles", 3000)


def test_a_later_lane_can_win_the_same_with_any_jobs():
    """6 triangles at the default budget: lane 0 alone (the search of old) ends at 7 pins;
    another lane's restart finds 6, the arrangement's own counting bound."""
    plan = _one_and_two("6-triangles", PlanOptions().budget)
    assert len(plan.fingers) == 6 and plan.search.lane > 0 and plan.held
    assert plan.search.best.startswith(f"lane {plan.search.lane}: ")


def test_cli_plan_json_is_the_same_with_jobs_1_and_2(tmp_path):
    from cli import main

    docs = []
    for jobs in (1, 2):
        out = tmp_path / f"j{jobs}"
        assert main(["4-squares", "--out", str(out), "--quiet", "--budget", "3000",
                     "--max-play", "inf",
                     "--jobs", str(jobs)]) == 0
        docs.append(without_timings(json.loads((out / "plan.json").read_text())))
    assert docs[0]["search"]["lanes"] == LANES
    assert docs[0] == docs[1]


def test_no_other_lane_where_the_greedy_spends_the_budget():
    plan = plan_object_set(builtin_set("3-triangles"),
                           options=PlanOptions(budget=300, max_play=math.inf), jobs=2)
    assert plan.search.lanes == 1 and plan.search.lane == 0


def test_the_lanes_run_wherever_the_greedy_leaves_budget():
    """Issue 14: 20 triangles at ``inf``, the default budget. The greedy spends 5300 of
    the 8000 units, which used to keep the other lanes from running (they ran only where
    the greedy left half). With the 2700 left, lane 2's first restart needs 12 pins: fewer
    than the greedy's 13, the reference code's exact minimum for its own arrangement."""
    plan = plan_object_set(builtin_set("20-triangles"),
                           options=PlanOptions(max_play=math.inf), jobs=2)
    assert plan.search.lanes == LANES and plan.search.best == "lane 2: restart 1"
    assert plan.immobilized and len(plan.fingers) == 12


def test_progress_sees_every_lane():
    calls = []
    plan = plan_object_set(builtin_set("5-triangles"),
                           options=PlanOptions(budget=3000, max_play=math.inf), jobs=2,
                           progress=lambda *a: calls.append(a))
    evaluated, fingers, spent, budget = calls[-1]
    assert (evaluated, spent) == (plan.search.evaluated, plan.search.spent)
    assert budget == LANES * 3000 and fingers == len(plan.fingers)


@pytest.mark.parametrize("name", ["2-triangles", "3-triangles",
                                  "fig5e-three-isosceles-and-concave"])
def test_the_counting_bound_rejects_no_arrangement_that_could_win(name, monkeypatch):
    """With the rejection before the MILP turned off, every arrangement goes to the MILP:
    the same plan (these sets reject some arrangements by the bound at this budget)."""
    s, opts = builtin_set(name), PlanOptions(budget=3000, max_play=math.inf)
    rejected = []
    keep = evaluation._may_hold

    def counted(problem, at_most):
        rejected.append(not keep(problem, at_most))
        return not rejected[-1]

    monkeypatch.setattr(evaluation, "_may_hold", counted)
    with_bound = plan_object_set(s, options=opts)
    monkeypatch.setattr(evaluation, "_may_hold", lambda problem, at_most: True)
    without = plan_object_set(s, options=opts)
    assert any(rejected)
    assert without_timings(with_bound.to_dict()) == without_timings(without.to_dict())


@pytest.mark.parametrize("lane", range(LANES))
def test_remembered_steps_lay_the_same_arrangements(lane):
    """A lane's memo of laid steps changes nothing but the time: the first candidates of
    every lane, with and without it."""
    s = builtin_set("5-triangles")
    parts = [p.polygon for p in s.parts]
    fresh = ArrangementSearch(parts, s.tol, seed=1, lane=lane)
    memo = ArrangementSearch(parts, s.tol, seed=1, lane=lane)
    for _ in range(8):
        a, b = fresh.next(), memo.next()
        fresh.memo.steps.clear()
        assert a == b
    assert memo.memo.steps and not fresh.memo.steps


def test_the_search_stats_add_up_over_lanes():
    plan = plan_object_set(builtin_set("5-triangles"),
                           options=PlanOptions(budget=3000, max_play=math.inf))
    s = plan.search
    assert s.lanes == LANES and s.spent > s.budget and not s.time_capped
    assert s.candidates >= s.evaluated and math.isfinite(s.used_s)


def test_tightening_runs_in_a_pool_with_the_same_plan_and_work(monkeypatch):
    """At the default play limit the tightening's runs from its starts go to the pool
    (sgmo.tighten._runs): the same plan, and the same counted work (the workers'
    simplex iterations are added to the planner's), as with one job."""
    import sgmo.tighten as tighten

    pooled = []

    def spy(job, tasks, *, jobs, done=None):
        pooled.append((len(tasks), jobs))
        return run_lanes(job, tasks, jobs=jobs, done=done)

    monkeypatch.setattr(tighten, "run_lanes", spy)
    s = builtin_set("2-squares")  # two starts: the held pins, and moved to play positions
    one = plan_object_set(s, jobs=1)
    assert pooled and all(j == 1 for _, j in pooled)
    pooled.clear()
    two = plan_object_set(s, jobs=2)
    assert any(n > 1 and j == 2 for n, j in pooled)  # some runs really went to the pool
    assert one.held and one.tight
    assert without_timings(one.to_dict()) == without_timings(two.to_dict())
    assert one.search.spent == two.search.spent


def test_a_held_arrangement_that_fits_the_bed_ranks_before_any_that_does_not():
    """Evaluation.key: held first, then within the extent (either way round), then pins.
    A random 9-part set's fewest-pin arrangement was 1.4 mm too tall for the bed, and the
    run ended with exit 2; the parts held apart in rows fit."""
    from sgmo.evaluation import Evaluation
    from sgmo.fingers import FingerSolution
    from sgmo.geometry import Polygon

    def laid(width: float, pins: int | None, extent=(100.0, 50.0)) -> Evaluation:
        box = Polygon(np.array([[0.0, 0.0], [width, 0.0], [width, 20.0], [0.0, 20.0]]))
        solution = None if pins is None else FingerSolution(((0, 0.5),) * pins, False, 4)
        return Evaluation(f"{width} mm, {pins} pins", [], [box], [], None, solution,
                          20.0 * width, 0.1, extent)

    assert laid(90.0, 8).fits and laid(45.0, 8).fits and not laid(120.0, 8).fits
    assert laid(45.0, 8, extent=(40.0, 60.0)).fits  # turned a quarter it fits
    assert laid(90.0, 9).key() < laid(120.0, 6).key()  # fits, with more pins
    assert laid(120.0, 6).key() < laid(90.0, None).key()  # held beats fitting, unheld
    assert laid(120.0, 6, extent=None).fits  # no extent: every box fits


def _answer() -> int:
    return 42


def _fails() -> int:
    raise ValueError("in the process beside")


def _solves() -> float:
    from sgmo.lp import LinearProgram

    lp = LinearProgram(np.array([[1.0, 1.0]]), np.array([1.0]), np.array([np.inf]),
                       np.zeros(2), np.full(2, np.inf))
    return lp.minimize(np.array([1.0, 2.0])).value


def test_beside_gives_its_answer_raises_its_error_and_is_not_counted():
    with Beside(_answer) as beside:
        assert beside.result() == 42
    with Beside(_fails) as beside, pytest.raises(ValueError, match="beside"):
        beside.result()
    before = iterations()
    with Beside(_solves, nice=True) as beside:
        assert beside.result() == pytest.approx(1.0)
    assert iterations() == before  # its simplex iterations are not this process's


def _where() -> tuple[str, int]:
    return "beside", os.getpid()


def _spin(seconds: float) -> float:
    end, x = time.process_time() + seconds, 0.0
    while time.process_time() < end:
        x += 1.0
    return x


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Beside forks on Linux only")
def test_an_answer_beside_is_waited_for_only_while_it_gets_a_share_of_a_core():
    """A process beside that gets no CPU (one at the lowest priority on a loaded machine;
    here one that sleeps) is stopped after a quarter of a second and the answer found
    here; one whose answer is in gives it."""
    here = ("here", os.getpid())
    with Beside(partial(time.sleep, 60)) as beside:
        started = time.monotonic()
        assert beside.result_or(lambda: here) == here
        assert time.monotonic() - started < 30 and beside._process is None  # stopped
    with Beside(_where) as beside:
        beside._process.join(timeout=60)
        where, pid = beside.result_or(lambda: here)
        assert where == "beside" and pid != os.getpid()


def _pool_then_sleep() -> None:
    run_lanes(_spin, [0.4, 0.4], jobs=2)
    time.sleep(60)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc is Linux's")
def test_the_cpu_a_process_group_used_counts_its_pools_workers():
    """A process beside whose two pool workers spin 0.4 s of CPU each, then sleeps: as a
    group it has used 0.8 s (a tick of 10 ms less, at most), the workers' time counted
    once they have ended too, so that a group waiting on its pool is not taken for a
    starved one."""
    with Beside(_pool_then_sleep) as beside:
        deadline, spent = time.monotonic() + 60, 0.0
        while spent < 0.78 and time.monotonic() < deadline:
            time.sleep(0.05)
            spent = lanes._group_cpu_s(beside._process.pid)
    assert 0.78 <= spent < 5.0


def test_beside_is_stopped_at_its_end_unasked():
    with Beside(partial(time.sleep, 60)) as beside:
        process = beside._process
        assert process.is_alive()
    assert not process.is_alive()  # stopped, not waited for


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Beside forks on Linux only")
def test_a_beside_stopped_as_it_starts_never_runs_its_parents_handler(monkeypatch):
    """SIGTERM the moment a process beside starts, before it has set its own handlers
    (widened here to 0.3 s): it is delivered once they are set, and the process ends by
    it. It ran the parent's handler that the fork copied (the CLI's, whose exception
    carried the process out of its work into the parent's stack: a second test worker,
    and the parent waiting for it for ever); this one exits 7 instead."""
    real = lanes.worker_signals

    def slow_start() -> None:
        time.sleep(0.3)
        real()

    monkeypatch.setattr(lanes, "worker_signals", slow_start)
    before = signal.signal(signal.SIGTERM, lambda *_: os._exit(7))
    try:
        beside = Beside(partial(time.sleep, 60))
        process = beside._process
        beside.cancel()
    finally:
        signal.signal(signal.SIGTERM, before)
    assert process.exitcode == -signal.SIGTERM


def _pid_then_sleep(path: Path) -> None:
    path.write_text(str(os.getpid()))
    time.sleep(60)


def _a_pool_that_sleeps(folder: Path) -> None:
    run_lanes(_pid_then_sleep, [folder / "a", folder / "b"], jobs=2)


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"  # a zombie has ended, whoever is yet to reap it


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Beside forks on Linux only")
def test_stopping_a_process_beside_stops_every_process_it_started(tmp_path):
    """The groups held apart run beside the search with a pool of their own: stopping
    them must stop the pool's workers too (they ran on as orphans, and a run whose
    output was piped never ended)."""
    with Beside(partial(_a_pool_that_sleeps, tmp_path)) as beside:
        for _ in range(600):
            if all((tmp_path / name).exists() for name in "ab"):
                break
            time.sleep(0.05)
        workers = [int((tmp_path / name).read_text()) for name in "ab"]
        assert all(_running(pid) for pid in workers)
        beside.cancel()
    for _ in range(100):
        if not any(_running(pid) for pid in workers):
            break
        time.sleep(0.05)
    assert not any(_running(pid) for pid in workers)


def _groups_here_or_slowly(parent: int, parts, holes, tol, options, clock, size, *, jobs,
                           closest):
    """A stand-in for sgmo.groups.grouped: where it ran; beside ``parent``, slowly for
    seven parts."""
    if os.getpid() != parent and len(parts) == 7:
        time.sleep(60)
    return size, closest, os.getpid()


def _ahead(monkeypatch, parts: int) -> planner._Ahead:
    monkeypatch.setattr(planner, "grouped", partial(_groups_here_or_slowly, os.getpid()))
    return planner._Ahead([None] * parts, [], None, PlanOptions(), SafetyClock(60), jobs=2)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Beside forks on Linux only")
def test_the_groups_are_held_apart_beside_the_search_and_taken_when_done(monkeypatch):
    """On a set of more than six parts the groups of six are held apart beside the
    search from its start: taken from there, and solved here where the process beside
    gets no share of a core (a process at the lowest priority on a loaded machine: the
    stand-in sleeps), or for another size."""
    here = os.getpid()
    with _ahead(monkeypatch, 20) as ahead:
        assert ahead.size == 6
        ahead.beside._process.join(timeout=60)  # done: its answer waits in the pipe
        size, closest, pid = ahead.grouped(6)
        assert (size, closest) == (6, False) and pid != here  # from beside
        assert ahead.grouped(6) == (6, False, here)  # taken once: asked again, solved here
        assert ahead.grouped(1) == (1, True, here)
    with _ahead(monkeypatch, 7) as ahead:
        started = time.monotonic()
        assert ahead.grouped(6) == (6, False, here)  # starved beside: solved here
        assert time.monotonic() - started < 30 and ahead.beside is None
    with _ahead(monkeypatch, 6) as ahead:
        assert ahead.beside is None  # six parts are placed again instead (_Again)


def test_the_groups_beside_stop_once_the_greedy_is_held_within_the_limit(monkeypatch):
    within = SimpleNamespace(solution=SimpleNamespace(within=True), fingers=30, fits=True)
    loose = SimpleNamespace(solution=SimpleNamespace(within=False), fingers=30, fits=True)
    unheld = SimpleNamespace(solution=None, fingers=math.inf, fits=True)
    for greedy, goes_on in ((within, False), (loose, True), (unheld, True)):
        with _ahead(monkeypatch, 20) as ahead:
            ahead.greedy_scored(greedy)
            assert (ahead.beside is not None) == goes_on


def test_the_greedys_other_placement_runs_beside_it(monkeypatch):
    """Three hexagons at 1 mm keep the greedy, and its second placement (8 pins, against 9
    from the first) wins: with two jobs it ran beside the first placement, so this process
    never asks for it, and the plan is the one placed in turn with one job."""
    asked = []
    real = planner.other_placement

    def counted(*args, **kwargs):
        asked.append(os.getpid())
        return real(*args, **kwargs)

    monkeypatch.setattr(planner, "other_placement", counted)
    # waited for however busy the machine running the tests is (where it gets less than
    # this share of a core, it is placed here instead: the same plan, found here)
    monkeypatch.setattr(lanes, "FAIR_SHARE", 0.0)
    s, opts = builtin_set("three-hexagons"), PlanOptions()
    one = plan_object_set(s, options=opts, jobs=1)
    assert asked == [os.getpid()]
    two = plan_object_set(s, options=opts, jobs=2)
    assert asked == [os.getpid()]  # the second came from the process beside
    assert len(one.fingers) == 8 and one.tight
    assert without_timings(one.to_dict()) == without_timings(two.to_dict())


def test_lanes_run_in_turn_score_an_arrangement_once(monkeypatch):
    """Three hexagons at ``inf``: the lanes' streams meet, and lanes run in one process
    take what another scored (the very same poses and count to beat) instead of scoring
    it again (fewer evaluations than arrangements scored, the same work counted), and
    the plan is that of two jobs, whose lanes each score their own."""
    calls = []
    real = planner.evaluate

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(planner, "evaluate", counted)
    options = PlanOptions(max_play=math.inf)
    one = plan_object_set(builtin_set("three-hexagons"), options=options, jobs=1)
    assert len(calls) < one.search.evaluated
    two = plan_object_set(builtin_set("three-hexagons"), options=options, jobs=2)
    assert without_timings(one.to_dict()) == without_timings(two.to_dict())


def test_a_stop_held_back_is_obeyed_after_unless_the_work_is_done():
    """Ctrl-C during :func:`stops.signals_held` raises :class:`stops.Stopped` once the
    block ends, whichever thread the signal reaches (a thread beside, as a pool's, took
    it where the main thread blocked it), and not at all where the block ends with
    :func:`stops.ignore_stops` (the CLI's files are in place by then); the handler
    before is back afterwards."""
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signal handlers are the main thread's: a Ctrl-C sent here would stop "
                    "the test run")
    before = signal.getsignal(signal.SIGINT)
    done = threading.Event()
    beside = threading.Thread(target=done.wait)
    beside.start()
    try:
        with pytest.raises(stops.Stopped) as stop, stops.stopped_by_signals(), \
                stops.signals_held():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)  # a signal not held would be handled by now
            reached = True
    finally:
        done.set()
        beside.join()
    assert reached and stop.value.code == 130 and str(stop.value) == "SIGINT"
    with stops.stopped_by_signals():
        with stops.signals_held():
            os.kill(os.getpid(), signal.SIGINT)
            stops.ignore_stops()
        time.sleep(0.01)  # a signal not dropped would be handled by now
    assert signal.getsignal(signal.SIGINT) is before


class _Dropper:
    """Stopped where Python drops the exception: in ``__del__``, as in an at-fork hook
    (logging's lock release, when SIGTERM came while a process forked)."""

    def __del__(self):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.01)  # the handler runs here, and its Stopped is dropped


def test_a_stop_whose_exception_python_dropped_is_raised_again(monkeypatch):
    """SIGTERM handled where Python drops exceptions ("Exception ignored in"): the work
    ran on without the processes the stop ended and failed on them ("cannot write ...:
    None", exit 2, in CI); now the failure that follows is the stop, and so is the end
    of :func:`stops.stopped_by_signals` where nothing failed."""
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signal handlers are the main thread's")
    dropped = []
    monkeypatch.setattr(sys, "unraisablehook", lambda what: dropped.append(what.exc_type))
    for fails in (True, False):
        with pytest.raises(stops.Stopped) as stop, stops.stopped_by_signals():
            _Dropper()  # made and dropped at once
            reached = True
            try:
                if fails:
                    raise OSError("a pipe to a process the stop ended")
            except OSError:
                stops.raise_if_stopped()
        assert reached and stop.value.code == 143
    assert dropped == [stops.Stopped, stops.Stopped]
    with stops.stopped_by_signals():
        pass  # a stop is the run's own: the next run starts with none
    stops.raise_if_stopped()


def _finish(path: Path, task: int) -> int:
    time.sleep(0.3)
    with open(path, "a") as done:
        done.write(f"{task}\n")
    return task


@pytest.mark.skipif(not lanes.forks(), reason="a pool forks on Linux only")
def test_an_interrupt_in_run_lanes_ends_its_workers_and_runs_no_task_left(tmp_path):
    """KeyboardInterrupt while the lanes' results come in (raised here by ``done``): the
    workers, which leave Ctrl-C to this process, are ended with the tasks not started,
    where the pool's shutdown waited for every task left."""
    log = tmp_path / "finished"

    def interrupt(result: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_lanes(partial(_finish, log), list(range(10)), jobs=2, done=interrupt)
    time.sleep(1.0)  # what was left would have finished by now
    assert len(log.read_text().split()) < 10
