"""tensegrity_client: a Python client of the tensegrityd HTTP API, standard library only.

    from tensegrity_client import Client
    client = Client()  # $TENSEGRITY_URL, else http://127.0.0.1:8080; the token as find_token finds it
    job = client.submit({"algorithm": {"name": "centralized"}, "budget": {"generations": 5}})
    job = client.wait(job["id"], progress=True)
    print(client.history_csv(job["id"]))
"""

from .client import (DEFAULT_TOKEN_FILE, DEFAULT_URL, FINAL_STATES, ApiError, Client, DaemonUnreachable,
                     experiment_progress_bar, find_token, is_loopback_url, progress_bar, read_csv)

__all__ = ["ApiError", "Client", "DaemonUnreachable", "DEFAULT_TOKEN_FILE", "DEFAULT_URL", "FINAL_STATES",
           "experiment_progress_bar", "find_token", "is_loopback_url", "progress_bar", "read_csv"]
