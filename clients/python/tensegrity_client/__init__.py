"""tensegrity_client: a typed Python client of the tensegrityd HTTP API.

    from tensegrity_client import Client
    client = Client()  # $TENSEGRITY_URL, else http://127.0.0.1:8080; the token as find_token finds it
    job = client.submit({"algorithm": {"name": "centralized"}, "budget": {"generations": 5}})
    job = client.wait(job["id"], progress=True)
    frame = client.history_df(job["id"])  # a pandas DataFrame when pandas is installed
    client.plot_history(job["id"]).figure.savefig("curve.png")  # needs the [plot] extra (matplotlib)

Install: pip install ./clients/python (clients/python/README.md).
"""

from pathlib import Path as _Path

from .client import (DEFAULT_TOKEN_FILE, DEFAULT_URL, FINAL_STATES, AlreadyExists, ApiError, Client,
                     DaemonUnreachable, EventStream, experiment_progress_bar, find_token, is_loopback_url,
                     progress_bar, read_csv)
from .frames import CurveRecord, HistoryRecord, JobRecord, have_pandas
from .plots import MissingPlotDependency

# The project's one version number (CMake's project() reads the same file): the daemon's version.
__version__: str = (_Path(__file__).parent / "VERSION").read_text(encoding="utf-8").strip()

__all__ = ["AlreadyExists", "ApiError", "Client", "CurveRecord", "DaemonUnreachable", "DEFAULT_TOKEN_FILE",
           "DEFAULT_URL", "EventStream", "FINAL_STATES", "HistoryRecord", "JobRecord", "MissingPlotDependency",
           "__version__", "experiment_progress_bar", "find_token", "have_pandas", "is_loopback_url",
           "progress_bar", "read_csv"]
