#!/usr/bin/env python3
"""The INSTALLED Python client package (pip install ./clients/python) against a live tensegrityd.

Run by test_package.py with the python of a fresh venv that has the package installed (never the source
tree on sys.path): the version equals the daemon's, typed frames (numeric dtypes), a two-arm experiment
into a data frame and a PNG plot, the events-based wait, lookup by name, tag and attribute, if_exists.

Usage: test_installed.py PATH_OF_TENSEGRITYD [unittest arguments]
"""
import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

import tensegrity_client
from tensegrity_client import AlreadyExists, ApiError, Client

TENSEGRITYD = ""
EPISODE = {"settle_s": 0.1, "duration_s": 0.3}
TINY = {"algorithm": {"name": "centralized", "population": 4, "survivors": 2}, "budget": {"generations": 2},
        "episode": EPISODE, "seed": 5, "test": {"seeds": 0}}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DAEMON = {}


def setUpModule():
    folder = tempfile.mkdtemp(prefix="tensegrity-pkg.")
    out = open(os.path.join(folder, "out"), "w+")
    process = subprocess.Popen([TENSEGRITYD, "--db", os.path.join(folder, "t.db"), "--listen", "127.0.0.1:0",
                                "--no-token", "--threads", "2"], stdout=out, stderr=subprocess.STDOUT)
    DAEMON.update(folder=folder, out=out, process=process)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        out.seek(0)
        for line in out.read().splitlines():
            if line.startswith("listening on "):
                DAEMON["url"] = "http://" + line.split()[-1]
                return
        if process.poll() is not None:
            break
        time.sleep(0.05)
    tearDownModule()
    raise RuntimeError("tensegrityd did not start")


def tearDownModule():
    process = DAEMON["process"]
    if process.poll() is None:
        process.terminate()
        process.wait(timeout=10)
    DAEMON["out"].close()
    shutil.rmtree(DAEMON["folder"], ignore_errors=True)


class InstalledTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.client = Client(DAEMON["url"], token="", timeout_s=30)

    def test_installed_not_the_source_tree(self):
        self.assertIn("site-packages", tensegrity_client.__file__)
        self.assertTrue(os.path.isfile(os.path.join(os.path.dirname(tensegrity_client.__file__), "py.typed")))

    def test_version_is_the_daemons(self):
        self.assertEqual(tensegrity_client.__version__, self.client.openapi()["info"]["version"])

    def test_history_frame_is_numeric_and_plots_to_png(self):
        import pandas
        job = self.client.submit(dict(TINY, name="pkg-history"))
        done = self.client.wait(job["id"], timeout_s=60)
        self.assertEqual(done["state"], "completed")
        frame = self.client.history_df(job["id"])
        self.assertIsInstance(frame, pandas.DataFrame)
        self.assertEqual(list(frame["generation"]), [1, 2])
        for column in ("generation", "evaluations", "best_m", "best_so_far_m", "mean_m"):
            self.assertTrue(pandas.api.types.is_numeric_dtype(frame[column]), (column, frame[column].dtype))
        # Best so far never falls (a relation, not a number).
        self.assertTrue(frame["best_so_far_m"].is_monotonic_increasing)
        ax = self.client.plot_history(frame)
        self.assert_png(ax, "history.png")

    def test_events_wait_sees_generations_and_the_end(self):
        job = self.client.submit(dict(TINY, name="pkg-events", budget={"generations": 3}))
        seen = []
        started = time.monotonic()
        done = self.client.wait(job["id"], timeout_s=60, poll_s=30, progress=seen.append)
        self.assertLess(time.monotonic() - started, 25)
        # poll_s=30 would take 30 s per poll: ending within the test's time means the events woke it.
        self.assertEqual(done["state"], "completed")
        generations = [r["progress"]["generation"] for r in seen]
        self.assertEqual(generations, sorted(generations))
        self.assertEqual(generations[-1], 3)
        # Without the stream, the same wait polls.
        polling = Client(DAEMON["url"], token="", timeout_s=30)
        polling.use_events = False
        self.assertEqual(polling.wait(job["id"], timeout_s=10, poll_s=0.05)["state"], "completed")

    def test_two_arm_experiment_frames_and_plot(self):
        import pandas
        created = self.client.create_experiment(
            name="pkg-exp", base=dict(TINY, budget={"generations": 2}), vary={"algorithm.population": [4, 6]},
            runs=2, tags=["pkg", "smoke"], user_attrs={"owner": "ana", "lr": 0.5, "final": False})
        started = time.monotonic()
        experiment = self.client.wait_experiment(created["id"], timeout_s=120, poll_s=30)
        self.assertLess(time.monotonic() - started, 60)  # woken by events, not 30 s polls
        self.assertEqual(experiment["state"], "completed")
        self.assertEqual(experiment["tags"], ["pkg", "smoke"])
        self.assertEqual(experiment["user_attrs"], {"owner": "ana", "lr": 0.5, "final": False})
        curves = self.client.experiment_df(created["id"])
        self.assertIsInstance(curves, pandas.DataFrame)
        self.assertEqual(len(curves), 2 * 2 * 2)  # arms x runs x generations
        self.assertEqual(curves["arm"].nunique(), 2)
        for column in ("run", "generation", "evaluations", "best_so_far_m"):
            self.assertTrue(pandas.api.types.is_numeric_dtype(curves[column]), (column, curves[column].dtype))
        runs = self.client.experiment_df(created["id"], table="runs")
        self.assertEqual(len(runs), 4)
        self.assertTrue(pandas.api.types.is_float_dtype(runs["final_fitness_m"]))
        comparisons = self.client.experiment_df(created["id"], table="comparisons")
        self.assertEqual(len(comparisons), 1)
        self.assertTrue(pandas.api.types.is_float_dtype(comparisons["p_value"]))
        ax = self.client.plot_experiment(created["id"])
        self.assertEqual(len(ax.get_lines()), 2)  # one line per arm
        self.assert_png(ax, "experiment.png")

        # Found by name, by tags (all must match) and by attributes; if_exists=load returns it.
        self.assertEqual([e["id"] for e in self.client.find_experiments(name="pkg-exp")], [created["id"]])
        self.assertEqual([e["id"] for e in self.client.find_experiments(tags=["smoke", "pkg"])], [created["id"]])
        self.assertEqual(self.client.find_experiments(tags=["pkg", "other"]), [])
        self.assertEqual(len(self.client.find_experiments(attrs={"owner": "ana", "lr": 0.5, "final": False})), 1)
        self.assertEqual(self.client.find_experiments(attrs={"lr": 0.25}), [])
        again = self.client.create_experiment(
            name="pkg-exp", base=dict(TINY, budget={"generations": 2}), vary={"algorithm.population": [4, 6]},
            runs=2, tags=["pkg", "smoke"], user_attrs={"owner": "ana", "lr": 0.5, "final": False}, if_exists="load")
        self.assertEqual(again["id"], created["id"])
        with self.assertRaises(AlreadyExists):
            self.client.create_experiment(name="pkg-exp", base=TINY, vary={"algorithm.population": [4]},
                                          runs=1, if_exists="load")
        with self.assertRaises(AlreadyExists):
            self.client.create_experiment(name="pkg-exp", base=TINY, vary={"algorithm.population": [4]},
                                          runs=1, if_exists="error")
        self.assertEqual(len(self.client.find_experiments(name="pkg-exp")), 1)

    def test_find_jobs_by_name_tag_attr_and_if_exists(self):
        spec = dict(TINY, name="pkg-find", tags=["find-me", "b"], user_attrs={"owner": "bo", "n": 3, "ok": True})
        job = self.client.submit(spec, if_exists="error")
        self.client.submit(dict(TINY, name="pkg-other", tags=["find-me"]))
        self.assertEqual(self.client.submit(spec, if_exists="load")["id"], job["id"])
        with self.assertRaises(AlreadyExists):
            self.client.submit(dict(spec, seed=6), if_exists="load")
        with self.assertRaises(AlreadyExists):
            self.client.submit(spec, if_exists="error")
        self.assertEqual(len(self.client.find_jobs(tags=["find-me"])), 2)
        self.assertEqual([j["id"] for j in self.client.find_jobs(tags=["find-me", "b"])], [job["id"]])
        self.assertEqual([j["id"] for j in self.client.find_jobs(name="pkg-find")], [job["id"]])
        self.assertEqual([j["id"] for j in self.client.find_jobs(attrs={"owner": "bo", "n": 3, "ok": True})],
                         [job["id"]])
        self.assertEqual(self.client.find_jobs(attrs={"n": 4}), [])
        self.assertEqual(self.client.find_jobs(attrs={"ok": False}), [])
        frame = self.client.jobs_df(tags=["find-me"])
        self.assertEqual(len(frame), 2)
        self.assertTrue(frame["generation"].dtype.kind in "iuf")
        self.assertEqual(frame.loc[frame["id"] == job["id"], "attr.owner"].item(), "bo")
        with self.assertRaises(ApiError) as caught:
            self.client.submit(dict(TINY, name="pkg-bad", tags=["no spaces"]))
        self.assertEqual((caught.exception.status, caught.exception.fields), (422, ["tags[0]"]))
        self.client.wait(job["id"], timeout_s=60)

    def test_read_csv_parses_numbers(self):
        rows = tensegrity_client.read_csv("job_id,generation,best_m,note\n7,1,0.5,\n")
        self.assertEqual(rows, [{"job_id": "7", "generation": 1, "best_m": 0.5, "note": None}])
        self.assertEqual(tensegrity_client.read_csv("a\n1\n", numbers=False), [{"a": "1"}])

    def assert_png(self, ax, name):
        path = os.path.join(DAEMON["folder"], name)
        ax.figure.savefig(path)
        with open(path, "rb") as f:
            self.assertEqual(f.read(8), PNG_SIGNATURE)
        self.assertGreater(os.path.getsize(path), 1000)


if __name__ == "__main__":
    TENSEGRITYD = sys.argv.pop(1)
    unittest.main(verbosity=2)
