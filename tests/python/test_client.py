#!/usr/bin/env python3
"""The Python client (clients/python/tensegrity_client) against a LIVE tensegrityd.

The test starts the real daemon on a free port with a fresh temporary database and its default token
(and a second one with a token file), drives every method of the client and checks the replies and the
errors, and how the client finds the token (find_token). Tiny job specs
(0.2 s settle, 0.5 s control) keep the whole run under a minute. The experiments tests run only when
POST /v1/experiments does not answer 501.

Usage: test_client.py PATH_OF_TENSEGRITYD [unittest arguments]   (or $TENSEGRITYD)
"""
import contextlib
import io
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import unittest
from unittest import mock

REPO = pathlib.Path(__file__).resolve().parents[2]
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, str(REPO / "clients" / "python"))

from tensegrity_client import ApiError, Client, DaemonUnreachable, is_loopback_url, read_csv  # noqa: E402

TENSEGRITYD = os.environ.get("TENSEGRITYD", "")
EPISODE = {"settle_s": 0.2, "duration_s": 0.5}
TINY = {"name": "py-tiny", "algorithm": {"name": "centralized", "population": 4, "survivors": 2},
        "budget": {"generations": 3}, "episode": EPISODE, "seed": 3}
LONG = dict(TINY, name="py-long", budget={"generations": 100000})


RUNNING = []  # the daemons started and not stopped yet


def kill_daemons_and_exit(signum, _frame):
    """SIGTERM (ctest's timeout) or SIGINT: no daemon outlives the test."""
    for daemon in RUNNING:
        daemon.process.kill()
        shutil.rmtree(daemon.dir, ignore_errors=True)
    os._exit(128 + signum)


class Daemon:
    """tensegrityd on 127.0.0.1:0 with its default database path, data/tensegrity.db, in its own temporary
    folder (so its default token is data/tensegrity.token there: token_file, and token once started)."""

    def __init__(self, *flags):
        self.dir = tempfile.mkdtemp(prefix="tensegrity-py.")
        self.token_file = os.path.join(self.dir, "data", "tensegrity.token")
        self.token = None
        self.out = open(os.path.join(self.dir, "daemon.out"), "w+")
        self.err = open(os.path.join(self.dir, "daemon.err"), "w+")
        self.process = subprocess.Popen(
            [TENSEGRITYD, "--db", os.path.join(self.dir, "data", "tensegrity.db"), "--listen", "127.0.0.1:0",
             "--threads", "2", *flags], stdout=self.out, stderr=self.err)
        RUNNING.append(self)
        self.url = None
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and self.url is None:
            if self.process.poll() is not None:
                raise RuntimeError("tensegrityd exited during start-up: " + self.log())
            self.out.seek(0)
            for line in self.out.read().splitlines():
                if line.startswith("listening on "):
                    self.url = "http://" + line.split()[-1]
            time.sleep(0.05)
        if self.url is None:
            self.stop()
            raise RuntimeError("tensegrityd did not report its port")
        if os.path.exists(self.token_file):
            with open(self.token_file) as f:
                self.token = f.read().strip()

    def log(self):
        self.err.seek(0)
        return self.err.read()[-3000:]

    def stop(self):
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        RUNNING.remove(self)
        self.out.close()
        self.err.close()
        shutil.rmtree(self.dir, ignore_errors=True)


DAEMON = None
# The methods that need pandas or matplotlib or the labels, tested on the installed package
# (tests/python/test_installed.py, ctest e2e_python_package).
TESTED_INSTALLED = {"experiment_df", "find_experiments", "find_jobs", "history_df", "jobs_df", "plot_experiment",
                    "plot_history"}
CALLED = set()  # the public methods of Client the tests called
EXPERIMENTS_SKIPPED = []


def count_calls(name, method):
    def counted(*args, **kwargs):
        CALLED.add(name)
        return method(*args, **kwargs)
    return counted


PUBLIC_METHODS = sorted(name for name, value in vars(Client).items() if callable(value) and not name.startswith("_"))
for _name in PUBLIC_METHODS:
    setattr(Client, _name, count_calls(_name, getattr(Client, _name)))


def setUpModule():
    global DAEMON
    if not TENSEGRITYD or not os.access(TENSEGRITYD, os.X_OK):
        raise RuntimeError(f"the path of tensegrityd is needed (argument or $TENSEGRITYD), got {TENSEGRITYD!r}")
    DAEMON = Daemon()


def tearDownModule():
    if DAEMON is not None:
        DAEMON.stop()
    # Every method of the client was called by some test (the experiments ones unless skipped).
    expected = {name for name in PUBLIC_METHODS
                if not (EXPERIMENTS_SKIPPED and "experiment" in name) and name not in TESTED_INSTALLED}
    if not unittest_selected_tests() and expected - CALLED:
        raise AssertionError(f"methods of Client no test called: {sorted(expected - CALLED)}")


def unittest_selected_tests():
    """True when the command line picked some tests (then not every method is meant to be called)."""
    return any(not arg.startswith("-") for arg in sys.argv[1:])


@contextlib.contextmanager
def in_folder(path):
    """The working folder is `path` inside the block."""
    before = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(before)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ClientTest(unittest.TestCase):
    """Shared: one client of the module's daemon and one completed tiny job."""

    completed = None

    @classmethod
    def setUpClass(cls):
        # A hung daemon fails the test, not the ctest timeout.
        cls.client = Client(DAEMON.url, token=DAEMON.token, timeout_s=30)
        if ClientTest.completed is None:
            job = cls.client.submit(TINY)
            ClientTest.completed = cls.client.wait(job["id"], timeout_s=60, poll_s=0.05)

    def wait_for(self, predicate, what, timeout_s=30):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            value = predicate()
            if value:
                return value
            time.sleep(0.02)
        self.fail(f"timed out waiting for {what}")


class JobsTest(ClientTest):

    def test_submit_returns_the_queued_job_with_defaults(self):
        job = self.client.submit(dict(TINY, name="py-submit"))
        self.assertEqual(job["name"], "py-submit")
        self.assertIn(job["state"], {"queued", "running"})
        self.assertEqual(job["spec"]["robot"]["rod_length_m"], 10.0)  # defaults filled in
        self.assertEqual(self.client.job(job["id"])["id"], job["id"])
        self.assertEqual(self.client.wait(job["id"], timeout_s=60, poll_s=0.05)["state"], "completed")

    def test_wait_ends_completed_and_calls_the_progress_callback(self):
        job = self.client.submit(dict(TINY, name="py-wait"))
        seen = []
        done = self.client.wait(job["id"], timeout_s=60, poll_s=0.05, progress=seen.append)
        self.assertEqual(done["state"], "completed")
        self.assertEqual(done["progress"]["generation"], 3)
        self.assertGreaterEqual(len(seen), 1)
        self.assertEqual(seen[-1]["state"], "completed")
        generations = [resource["progress"]["generation"] for resource in seen]
        self.assertEqual(generations, sorted(generations))  # progress only goes forward

    def test_wait_draws_a_progress_bar_on_stderr(self):
        job = self.client.submit(dict(TINY, name="py-bar"))
        stderr = io.StringIO()
        with contextlib.redirect_stderr(stderr):
            self.client.wait(job["id"], timeout_s=60, poll_s=0.05, progress=True)
        text = stderr.getvalue()
        self.assertIn("[########################] generation 3/3", text)
        self.assertIn("evaluations 8", text)  # 4, then 2 new copies in each of 2 generations
        self.assertTrue(text.endswith("\n"))

    def test_wait_times_out(self):
        job = self.client.submit(dict(LONG, name="py-timeout"))
        try:
            started = time.monotonic()
            with self.assertRaises(TimeoutError):
                self.client.wait(job["id"], timeout_s=0.3, poll_s=0.05)
            self.assertLess(time.monotonic() - started, 5)
        finally:
            self.client.cancel(job["id"])

    def test_history_as_dicts_and_as_csv(self):
        job_id = self.completed["id"]
        rows = self.client.history(job_id)
        self.assertEqual([row["generation"] for row in rows], [1, 2, 3])
        self.assertEqual([row["evaluations"] for row in rows], [4, 6, 8])
        self.assertEqual(rows[-1]["best_so_far_m"], self.completed["progress"]["best_fitness_m"])
        self.assertEqual([row["generation"] for row in self.client.history(job_id, after=1)], [2, 3])
        text = self.client.history_csv(job_id)
        self.assertTrue(text.startswith(
            "generation,evaluations,reevaluations,best_m,best_so_far_m,mean_m,median_m,worst_m,wall_s,"
            "best_froude_number,best_so_far_froude_number\n"))
        csv_rows = read_csv(text)
        self.assertEqual(len(csv_rows), 3)
        for json_row, csv_row in zip(rows, csv_rows):
            for key in ("generation", "evaluations", "best_m", "best_so_far_m", "mean_m", "median_m", "worst_m"):
                self.assertEqual(float(csv_row[key]), json_row[key], key)  # the same exact numbers
        self.assertEqual(len(read_csv(self.client.history_csv(job_id, after=2))), 1)

    def test_events_log_the_jobs_life(self):
        job_id = self.completed["id"]
        events = self.client.events(job_id)
        self.assertEqual(events[0]["kind"], "state")
        self.assertTrue(events[0]["message"].startswith("created"), events[0])
        self.assertIn("running -> completed", events[-1]["message"])
        self.assertTrue(all(event["job_id"] == job_id for event in events))
        self.assertEqual(self.client.events(job_id, after=events[0]["id"]), events[1:])

    def test_population_and_best(self):
        job_id = self.completed["id"]
        population = self.client.population(job_id)
        self.assertEqual(len(population["populations"][0]["members"]), 4)
        best = self.client.best(job_id)
        self.assertEqual(best["fitness_m"], self.completed["progress"]["best_fitness_m"])
        self.assertEqual(len(best["genome"]), 96)
        self.assertEqual(len(best["cables"]), 24)
        self.assertEqual(best["job_id"], job_id)

    def test_list_one_page_and_iterate_every_page(self):
        ids = {self.client.submit(dict(TINY, name=f"py-list-{i}"))["id"] for i in range(3)}
        page = self.client.jobs(limit=1)
        self.assertEqual(len(page["jobs"]), 1)
        self.assertTrue(page["next_page_token"])
        second = self.client.jobs(limit=1, page_token=page["next_page_token"])
        self.assertNotEqual(second["jobs"][0]["id"], page["jobs"][0]["id"])
        by_one = [job["id"] for job in self.client.iter_jobs(page_size=1)]
        by_all = [job["id"] for job in self.client.iter_jobs(page_size=1000)]
        self.assertEqual(by_one, by_all)  # the same jobs, in the same order, none twice
        self.assertEqual(len(by_one), len(set(by_one)))
        self.assertLessEqual(ids, set(by_one))
        completed = list(self.client.iter_jobs(status="completed", page_size=2))
        self.assertTrue(completed)
        self.assertTrue(all(job["state"] == "completed" for job in completed))
        for job_id in ids:
            self.client.wait(job_id, timeout_s=60, poll_s=0.05)

    def test_pause_resume_cancel_delete(self):
        job = self.client.submit(dict(LONG, name="py-control"))
        job_id = job["id"]
        self.wait_for(lambda: self.client.job(job_id)["progress"]["generation"] >= 1, "a first generation")
        self.assertEqual(self.client.pause(job_id)["state"], "paused")
        generation = self.client.job(job_id)["progress"]["generation"]
        self.assertEqual(self.client.resume(job_id)["state"], "queued")
        self.wait_for(lambda: self.client.job(job_id)["progress"]["generation"] > generation, "resumed progress")
        self.assertEqual(self.client.cancel(job_id)["state"], "cancelled")
        with self.assertRaises(ApiError) as caught:
            self.client.pause(job_id)
        self.assertEqual(caught.exception.status, 409)
        self.assertEqual(self.client.delete(job_id), {"id": job_id, "deleted": True})
        with self.assertRaises(ApiError) as caught:
            self.client.job(job_id)
        self.assertEqual(caught.exception.status, 404)

    def test_delete_a_running_job_is_refused(self):
        job_id = self.client.submit(dict(LONG, name="py-running"))["id"]
        try:
            self.wait_for(lambda: self.client.job(job_id)["state"] == "running", "a running job")
            with self.assertRaises(ApiError) as caught:
                self.client.delete(job_id)
            self.assertEqual(caught.exception.status, 409)
        finally:
            self.client.cancel(job_id)

    def test_extend_adds_generations(self):
        job_id = self.client.wait(self.client.submit(dict(TINY, name="py-extend"))["id"], 60, 0.05)["id"]
        extended = self.client.extend(job_id, generations=2)
        self.assertEqual(extended["spec"]["budget"]["generations"], 5)
        self.assertEqual(self.client.wait(job_id, timeout_s=60, poll_s=0.05)["progress"]["generation"], 5)
        with self.assertRaises(ApiError) as caught:
            self.client.extend(job_id, evaluations=0)
        self.assertEqual(caught.exception.status, 422)
        self.assertEqual(caught.exception.fields, ["evaluations"])


class PoliciesTest(ClientTest):

    def test_list_iterate_and_get(self):
        job_id = self.completed["id"]
        page = self.client.policies(job_id=job_id)
        self.assertEqual(len(page["policies"]), 1)
        policy_id = page["policies"][0]["id"]
        self.assertEqual(self.client.policy(policy_id)["fitness_m"], self.completed["progress"]["best_fitness_m"])
        everything = list(self.client.iter_policies(page_size=1))
        self.assertIn(policy_id, [policy["id"] for policy in everything])
        best_first = [p["fitness_m"] for p in self.client.iter_policies(sort="-fitness", page_size=2)]
        scored = [fitness for fitness in best_first if fitness is not None]  # imported ones have none
        self.assertTrue(scored)
        self.assertEqual(scored, sorted(scored, reverse=True))

    def test_a_completed_jobs_best_has_its_held_out_test(self):
        job = self.completed
        best = self.client.best(job["id"])
        test = job["best_test"]
        self.assertEqual(test, best["test"])
        self.assertEqual(test["seeds"], 10)  # the default test block
        self.assertEqual(len(test["distances_m"]), 10)
        self.assertAlmostEqual(test["mean_m"], sum(test["distances_m"]) / 10, places=12)
        self.assertEqual(test["perturbation"], {"start_jitter_m": 0.05})
        self.assertEqual(job["progress"]["test_evaluations"], 10)
        # The stored test is returned; a test on the first 2 seeds is recomputed equal and not stored.
        reply = self.client.test(best["id"])
        self.assertEqual(reply, {"policy_id": best["id"], "test": test, "stored": True})
        subset = self.client.test(best["id"], seeds=2)
        self.assertFalse(subset["stored"])
        self.assertEqual(subset["test"]["distances_m"], test["distances_m"][:2])
        with self.assertRaises(ApiError) as caught:
            self.client.test(best["id"], seeds=101)
        self.assertEqual(caught.exception.fields, ["seeds"])

    def test_import_keeps_the_cables(self):
        best = self.client.best(self.completed["id"])
        imported = self.client.import_policy({"cables": best["cables"]})
        self.assertNotEqual(imported["id"], best["id"])
        self.assertEqual(imported["cables"], best["cables"])
        with self.assertRaises(ApiError) as caught:
            self.client.import_policy({})
        self.assertEqual(caught.exception.status, 422)

    def test_evaluate_is_a_job_with_results(self):
        best = self.client.best(self.completed["id"])
        job = self.client.evaluate(best["id"], seeds=[1, 2], episode=EPISODE)
        self.assertIn(job["state"], {"queued", "running"})
        stderr = io.StringIO()
        with contextlib.redirect_stderr(stderr):
            done = self.client.wait(job["id"], timeout_s=60, poll_s=0.05, progress=True)
        self.assertIn("evaluation on 2 seeds: completed", stderr.getvalue())
        self.assertEqual(done["state"], "completed")
        self.assertEqual([result["seed"] for result in done["results"]], [1, 2])
        self.assertEqual(done["spec"]["episode"]["duration_s"], 0.5)
        # The request as a dict, with keywords added to it.
        job = self.client.evaluate(best["id"], {"seeds": [4]}, episode=EPISODE, condition={"noise": 0.1})
        done = self.client.wait(job["id"], timeout_s=60, poll_s=0.05)
        self.assertEqual(done["spec"]["seeds"], [4])
        self.assertEqual(done["spec"]["condition"]["noise"], 0.1)

    def test_evaluation_csv(self):
        best = self.client.best(self.completed["id"])
        job = self.client.wait(self.client.evaluate(best["id"], seeds=[1, 2], episode=EPISODE)["id"], 60, 0.05)
        text = self.client.job_csv(job["id"])
        if text.lstrip().startswith("{"):
            self.skipTest("this daemon has no evaluation CSV yet (GET /v1/jobs/{id}?format=csv answers JSON)")
        rows = read_csv(text)
        self.assertEqual(len(rows), 2)  # one level, two seeds
        self.assertEqual(sorted(row["seed"] for row in rows), [1, 2])  # read_csv parses numbers
        self.assertEqual(sorted(float(row["distance_m"]) for row in rows),
                         sorted(result["distance_m"] for result in job["results"]))

    def test_evaluate_passes_extra_keys_through(self):
        best = self.client.best(self.completed["id"])
        with self.assertRaises(ApiError) as caught:
            self.client.evaluate(best["id"], episode=EPISODE, no_such_key=1)
        self.assertEqual(caught.exception.status, 422)
        self.assertEqual(caught.exception.fields, ["no_such_key"])  # it reached the daemon
        try:
            job = self.client.evaluate(best["id"], episode=EPISODE, count=3)
        except ApiError as error:
            if error.fields == ["count"]:
                self.skipTest("this daemon has no `count` in evaluation requests yet")
            raise
        done = self.client.wait(job["id"], timeout_s=60, poll_s=0.05)
        self.assertEqual(done["state"], "completed")
        self.assertEqual(len(done["results"]), 3)

    def test_evaluate_a_sweep(self):
        best = self.client.best(self.completed["id"])
        try:
            job = self.client.evaluate(best["id"], seeds=[1, 2], episode=EPISODE, sweep={"noise": [0, 0.1]})
        except ApiError as error:
            if error.fields == ["sweep"]:
                self.skipTest("this daemon has no `sweep` in evaluation requests yet")
            raise
        done = self.client.wait(job["id"], timeout_s=60, poll_s=0.05)
        self.assertEqual(done["state"], "completed")
        self.assertEqual(len(done["levels"]), 2)
        self.assertEqual(len(done["results"]), 4)  # 2 levels x 2 seeds
        self.assertEqual(len(read_csv(self.client.job_csv(job["id"]))), 4)

    def test_trajectory(self):
        best = self.client.best(self.completed["id"])
        trajectory = self.client.trajectory(best["id"], fps=10, episode=EPISODE)
        self.assertEqual(trajectory["fps"], 10)
        self.assertEqual(len(trajectory["layout"]["rods"]), 6)
        self.assertEqual(len(trajectory["layout"]["cables"]), 24)
        self.assertGreaterEqual(len(trajectory["frames"]), 5)  # 0.5 s of control at 10 frames per second
        self.assertEqual(len(trajectory["frames"][0]["nodes"]), 12)
        noisy = self.client.trajectory(best["id"], fps=10, episode=EPISODE, condition="noise:0.1", seed=1)
        as_dict = self.client.trajectory(best["id"], fps=10, episode=EPISODE, condition={"noise": 0.1}, seed=1)
        self.assertEqual(noisy, as_dict)  # the shorthand and the JSON condition are the same condition
        with self.assertRaises(ApiError) as caught:
            self.client.trajectory(best["id"], fps=0)
        self.assertEqual(caught.exception.fields, ["fps"])

    def test_trajectory_csv(self):
        best = self.client.best(self.completed["id"])
        text = self.client.trajectory_csv(best["id"], fps=10, episode=EPISODE)
        if text.lstrip().startswith("{"):
            self.skipTest("this daemon has no trajectory CSV yet (?format=csv answers JSON)")
        rows = read_csv(text)
        self.assertIn("t_s", rows[0])
        self.assertEqual(len(rows), len(self.client.trajectory(best["id"], fps=10, episode=EPISODE)["frames"]))


class ErrorsTest(ClientTest):

    def test_problem_details(self):
        with self.assertRaises(ApiError) as caught:
            self.client.job("999999")
        error = caught.exception
        self.assertEqual((error.status, error.title), (404, "Not Found"))
        self.assertTrue(error.detail)
        self.assertEqual(error.type, "/problems/not-found")
        self.assertEqual(error.problem["status"], 404)
        self.assertIn("GET /v1/jobs/999999: 404", str(error))

    def test_invalid_spec_names_each_field(self):
        with self.assertRaises(ApiError) as caught:
            self.client.submit({"algorithm": {"name": "centralized", "population": -1}, "seed": "x"})
        error = caught.exception
        self.assertEqual(error.status, 422)
        self.assertEqual(sorted(error.fields), ["algorithm.population", "seed"])
        self.assertIn("algorithm.population:", str(error))

    def test_no_daemon_names_the_url_and_says_to_start_it(self):
        url = f"http://127.0.0.1:{free_port()}"
        with self.assertRaises(DaemonUnreachable) as caught:
            Client(url).health()
        message = str(caught.exception)
        self.assertIn(f"cannot reach {url}", message)
        self.assertIn("is tensegrityd running? start it with: tensegrityd", message)
        self.assertIsInstance(caught.exception, ConnectionError)


class EnvironmentAndTokenTest(unittest.TestCase):

    def test_url_from_the_environment_else_the_default(self):
        with mock.patch.dict(os.environ, {"TENSEGRITY_URL": DAEMON.url + "/"}):
            self.assertEqual(Client().url, DAEMON.url)
            self.assertEqual(Client().health()["status"], "ok")
            self.assertEqual(Client("http://example.invalid:1").url, "http://example.invalid:1")  # argument wins
        with mock.patch.dict(os.environ, {}, clear=True), in_folder(tempfile.gettempdir()):
            self.assertEqual(Client().url, "http://127.0.0.1:8080")
            self.assertIsNone(Client().token)  # no data/tensegrity.token here

    def test_token_from_the_argument_or_the_environment(self):
        daemon = None
        try:
            token_dir = tempfile.mkdtemp(prefix="tensegrity-py-token.")
            token_file = os.path.join(token_dir, "token")
            with open(token_file, "w") as f:
                f.write("py-s3cret\n")
            os.chmod(token_file, 0o600)
            daemon = Daemon("--token-file", token_file)
            with mock.patch.dict(os.environ, {}, clear=True):
                self.assertEqual(Client(daemon.url).health()["status"], "ok")  # needs no token
                with self.assertRaises(ApiError) as caught:
                    Client(daemon.url).jobs()
                self.assertEqual(caught.exception.status, 401)
                with self.assertRaises(ApiError):
                    Client(daemon.url, token="wrong").jobs()
                self.assertEqual(Client(daemon.url, token="py-s3cret").jobs()["jobs"], [])
            with mock.patch.dict(os.environ, {"TENSEGRITY_TOKEN": "py-s3cret"}):
                self.assertEqual(Client(daemon.url).jobs()["jobs"], [])
        finally:
            if daemon:
                daemon.stop()
            shutil.rmtree(token_dir, ignore_errors=True)


    def test_default_token_file_of_the_daemon(self):
        """find_token: token, token_file, $TENSEGRITY_TOKEN, $TENSEGRITY_TOKEN_FILE, then
        data/tensegrity.token in the working folder (the daemon's default), for a loopback URL only."""
        self.assertTrue(DAEMON.token and len(DAEMON.token) == 64, DAEMON.token)
        elsewhere = tempfile.mkdtemp(prefix="tensegrity-py-elsewhere.")
        wrong = os.path.join(elsewhere, "wrong.token")
        with open(wrong, "w") as f:
            f.write("wrong\n")
        port = DAEMON.url.rsplit(":", 1)[1]
        try:
            with mock.patch.dict(os.environ, {}, clear=True):
                # In the daemon's folder: its default file, with nothing else set.
                with in_folder(DAEMON.dir):
                    client = Client(DAEMON.url)
                    self.assertEqual(client.token, DAEMON.token)
                    self.assertIn("jobs", client.jobs())
                    self.assertEqual(Client(f"http://localhost:{port}").token, DAEMON.token)
                    # Never sent to an address that is not loopback, however it is spelt.
                    for url in (f"http://192.0.2.1:{port}", f"http://127.0.0.1.example.invalid:{port}",
                                f"http://example.invalid:{port}"):
                        self.assertIsNone(Client(url).token, url)
                    # Everything explicit comes first.
                    self.assertEqual(Client(DAEMON.url, token="given").token, "given")
                    self.assertEqual(Client(DAEMON.url, token_file=wrong).token, "wrong")
                    with mock.patch.dict(os.environ, {"TENSEGRITY_TOKEN_FILE": wrong}):
                        self.assertEqual(Client(DAEMON.url).token, "wrong")
                        with mock.patch.dict(os.environ, {"TENSEGRITY_TOKEN": "env"}):
                            self.assertEqual(Client(DAEMON.url).token, "env")
                # Elsewhere: no token, a 401; $TENSEGRITY_TOKEN_FILE names the daemon's file.
                with in_folder(elsewhere):
                    with self.assertRaises(ApiError) as caught:
                        Client(DAEMON.url).jobs()
                    self.assertEqual(caught.exception.status, 401)
                    with mock.patch.dict(os.environ, {"TENSEGRITY_TOKEN_FILE": DAEMON.token_file}):
                        self.assertIn("jobs", Client(DAEMON.url).jobs())
                        self.assertEqual(Client(f"http://192.0.2.1:{port}").token, DAEMON.token)  # explicit
        finally:
            shutil.rmtree(elsewhere, ignore_errors=True)

    def test_loopback_urls(self):
        for url in ("http://127.0.0.1:8080", "http://127.1.2.3:1/x", "http://LOCALHOST:8080", "http://[::1]:8080",
                    "http://user@localhost:8080"):
            self.assertTrue(is_loopback_url(url), url)
        for url in ("http://127.attacker.example:8080", "http://127.0.0.1.nip.io:8080", "http://0.0.0.0:8080",
                    "http://192.0.2.1:8080", "http://[::2]:8080", "http://127.1:8080", "http://localhost.evil:1", ""):
            self.assertFalse(is_loopback_url(url), url)


class OperationsTest(ClientTest):

    def test_health_metrics_openapi(self):
        self.assertEqual(self.client.health()["status"], "ok")
        metrics = self.client.metrics()
        self.assertIn("# TYPE tensegrity_jobs gauge", metrics)
        self.assertRegex(metrics, r'tensegrity_jobs\{state="completed"\} [1-9]')
        document = self.client.openapi()
        self.assertEqual(document["paths"]["/v1/jobs"]["post"]["operationId"], "createJob")

    def test_backup(self):
        # Backups go only under the daemon's backup folder, by default the database's folder.
        folder = tempfile.mkdtemp(prefix="backup.", dir=os.path.join(DAEMON.dir, "data"))
        try:
            path = os.path.join(folder, "copy.db")
            reply = self.client.backup(path)
            self.assertEqual(reply["path"], path)
            self.assertGreater(reply["size_bytes"], 0)
            self.assertEqual(os.path.getsize(path), reply["size_bytes"])
            with self.assertRaises(ApiError) as caught:
                self.client.backup("relative.db")
            self.assertEqual((caught.exception.status, caught.exception.fields), (422, ["path"]))
        finally:
            shutil.rmtree(folder, ignore_errors=True)


class ExperimentsTest(ClientTest):
    """Written to the contract of DESIGN.md §11/§12: POST {name, base, vary | arms, runs}, GET with the
    summary per arm and between arms, GET ?format=csv, the list, DELETE."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        try:
            cls.client.create_experiment({})
        except ApiError as error:
            if error.status == 501:
                EXPERIMENTS_SKIPPED.append(True)
                raise unittest.SkipTest("POST /v1/experiments answers 501 (not implemented in this daemon)")

    def test_create_wait_summary_csv_list_delete(self):
        base = dict(TINY, name="py-exp-base", budget={"generations": 2})
        created = self.client.create_experiment(name="py-exp", base=base,
                                                vary={"algorithm.population": [4, 6]}, runs=2)
        experiment_id = created["id"]
        seen = []
        experiment = self.client.wait_experiment(experiment_id, timeout_s=120, poll_s=0.1, progress=seen.append)
        self.assertTrue(seen)
        self.assertEqual(experiment["state"], "completed")
        self.assertEqual(len(experiment["jobs"]), 4)  # 2 arms x 2 runs
        self.assertTrue(all(job["state"] == "completed" for job in experiment["jobs"]))
        arms = experiment["summary"]["arms"]
        self.assertEqual(len(arms), 2)
        for arm in arms:
            self.assertEqual(arm["completed"], 2)
            finals = [self.client.job(job["job_id"])["progress"]["best_fitness_m"]
                      for job in experiment["jobs"] if job["arm"] == arm["arm"]]
            self.assertAlmostEqual(arm["final_mean_m"], sum(finals) / 2, places=12)
            self.assertIn("final_sd_m", arm)
            self.assertEqual(len(arm["ci95_m"]), 2)
        comparisons = experiment["summary"]["comparisons"]
        self.assertEqual(len(comparisons), 1)
        self.assertIn("p_value", comparisons[0])
        self.assertIn("mann_whitney_p", comparisons[0])
        # One comparison: Holm leaves its p alone; two algorithm blocks share no random stream to pair on.
        self.assertEqual(comparisons[0]["p_value_holm"], comparisons[0]["p_value"])
        self.assertEqual(comparisons[0]["wilcoxon_absent"], "algorithm_differs")
        self.assertEqual([arm["n_eff"] for arm in arms], [2, 2])

        curves = read_csv(self.client.experiment_csv(experiment_id))  # table=curves, the default
        self.assertEqual(len(curves), 4 * 2)  # one row per arm, run and generation
        self.assertEqual({row["arm"] for row in curves}, {arm["arm"] for arm in arms})
        runs = read_csv(self.client.experiment_csv(experiment_id, table="runs"))
        self.assertEqual(len(runs), 4)
        self.assertIn("final_fitness_m", runs[0])
        table = read_csv(self.client.experiment_csv(experiment_id, table="comparisons"))
        self.assertEqual(len(table), 1)
        self.assertEqual(set(table[0]), set(comparisons[0]))

        page = self.client.experiments(limit=1)
        self.assertEqual(len(page["experiments"]), 1)
        self.assertIn(experiment_id, [e["id"] for e in self.client.iter_experiments(page_size=1)])

        stderr = io.StringIO()
        with contextlib.redirect_stderr(stderr):
            self.client.wait_experiment(experiment_id, timeout_s=10, progress=True)
        self.assertIn("completed  jobs 4/4 ended", stderr.getvalue())

        self.client.delete_experiment(experiment_id)
        with self.assertRaises(ApiError) as caught:
            self.client.experiment(experiment_id)
        self.assertEqual(caught.exception.status, 404)

    def test_pause_resume_cancel(self):
        created = self.client.create_experiment(name="py-exp-long", base=LONG,
                                                arms=[{"name": "only", "set": {}}], runs=1)
        experiment_id = created["id"]
        try:
            self.assertEqual(self.client.pause_experiment(experiment_id)["state"], "paused")
            self.assertIn(self.client.resume_experiment(experiment_id)["state"], {"queued", "running"})
            with self.assertRaises(TimeoutError):
                self.client.wait_experiment(experiment_id, timeout_s=0.3, poll_s=0.05)
        finally:
            cancelled = self.client.cancel_experiment(experiment_id)
        self.assertEqual(cancelled["state"], "cancelled")
        self.assertEqual(self.client.wait_experiment(experiment_id, timeout_s=30, poll_s=0.05)["state"], "cancelled")

    def test_invalid_request_names_the_field(self):
        with self.assertRaises(ApiError) as caught:
            self.client.create_experiment(name="py-bad", base=TINY, vary={"algorithm.population": [-1]}, runs=2)
        self.assertEqual(caught.exception.status, 422)
        self.assertTrue(any("algorithm.population" in field for field in caught.exception.fields),
                        caught.exception.fields)

    def test_unknown_experiment(self):
        with self.assertRaises(ApiError) as caught:
            self.client.experiment("999999")
        self.assertEqual(caught.exception.status, 404)


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, kill_daemons_and_exit)
    signal.signal(signal.SIGINT, kill_daemons_and_exit)
    if len(sys.argv) > 1 and not sys.argv[1].startswith("-"):
        TENSEGRITYD = sys.argv.pop(1)
    unittest.main(verbosity=2)
