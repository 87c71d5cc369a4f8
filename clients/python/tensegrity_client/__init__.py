"""tensegrity_client: a Python client of the tensegrityd HTTP API, standard library only.

    from tensegrity_client import Client
    client = Client()                       # $TENSEGRITY_URL, else http://127.0.0.1:8080; $TENSEGRITY_TOKEN
    job = client.submit({"algorithm": {"name": "centralized"}, "budget": {"generations": 5}})
    job = client.wait(job["id"], progress=True)
    print(client.history_csv(job["id"]))
"""

from .client import (DEFAULT_URL, FINAL_STATES, ApiError, Client, DaemonUnreachable, experiment_progress_bar,
                     progress_bar, read_csv)

__all__ = ["ApiError", "Client", "DaemonUnreachable", "DEFAULT_URL", "FINAL_STATES", "experiment_progress_bar",
           "progress_bar", "read_csv"]
