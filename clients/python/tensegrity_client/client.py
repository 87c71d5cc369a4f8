"""A client of the tensegrityd HTTP API (docs/DESIGN.md §11, §12), standard library only at its core.

Every method is one route: it sends the request, and returns the parsed JSON reply (a dict), or the text
of a CSV or Prometheus reply. An error reply raises ApiError carrying the problem+json; no daemon at the
URL raises DaemonUnreachable. The *_df methods return pandas DataFrames when pandas is importable (else
lists of records with numbers parsed); the plot_* methods need matplotlib (the [plot] extra).
"""

from __future__ import annotations

import http.client
import ipaddress
import json
import os
import queue
import sys
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any, Literal, Optional, Union

from . import frames, plots

JsonDict = dict[str, Any]
# A progress argument of wait(): None/False (none), True (a bar on stderr) or a callable of each resource.
Progress = Union[None, bool, Callable[[JsonDict], Any]]
# A user attribute's value (a spec's "user_attrs").
AttrValue = Union[str, int, float, bool]

DEFAULT_URL = "http://127.0.0.1:8080"
# The token file of a daemon started in the working folder with its default --db (data/tensegrity.db).
DEFAULT_TOKEN_FILE = os.path.join("data", "tensegrity.token")

# A job in one of these states does not change any more (paused and interrupted ones may resume).
FINAL_STATES = frozenset({"completed", "failed", "cancelled"})


class ApiError(Exception):
    """An error reply of the daemon (application/problem+json, RFC 9457).

    status, title, detail, type and instance are the problem's members; errors is its list of
    {"field", "message"} (empty when the problem names no field); problem is the whole parsed body.
    """

    def __init__(self, status, problem, method="", path=""):
        self.status = status
        self.problem = problem
        self.title = problem.get("title", "")
        self.detail = problem.get("detail", "")
        self.type = problem.get("type", "")
        self.instance = problem.get("instance", "")
        self.errors = list(problem.get("errors") or [])
        self.method = method
        self.path = path
        text = f"{method} {path}: {status} {self.title}".strip()
        if self.detail:
            text += f": {self.detail}"
        for error in self.errors:
            text += f"\n  {error.get('field', '')}: {error.get('message', '')}"
        super().__init__(text)

    @property
    def fields(self):
        """The names of the fields the problem finds fault with, e.g. ["algorithm.samples"]."""
        return [error.get("field", "") for error in self.errors]


class AlreadyExists(ValueError):
    """submit or create_experiment with if_exists: a job or experiment of that name exists (if_exists
    "error"), or exists with a different request (if_exists "load"). existing is its resource."""

    def __init__(self, message, existing):
        self.existing = existing
        super().__init__(message)


class DaemonUnreachable(ConnectionError):
    """No daemon answered at the URL (refused, unknown host, timed out)."""

    def __init__(self, url, reason):
        self.url = url
        self.reason = reason
        host_port = urllib.parse.urlsplit(url).netloc or "HOST:PORT"
        super().__init__(
            f"cannot reach {url}: {reason}; is tensegrityd running? start it with: "
            f"tensegrityd --db data/tensegrity.db --listen {host_port}")


class Repeated(list):
    """A query parameter given once per item (attr=a:1&attr=b:2), where a list is sent as JSON."""


def _query(params):
    """The query string of the params whose value is not None; dict or list values are sent as JSON, a
    Repeated value once per item."""
    items = []
    for key, value in params.items():
        if value is None:
            continue
        if isinstance(value, Repeated):
            items.extend((key, str(item)) for item in value)
            continue
        if isinstance(value, (dict, list)):
            value = json.dumps(value, separators=(",", ":"))
        elif isinstance(value, bool):
            value = "true" if value else "false"
        items.append((key, str(value)))
    return "?" + urllib.parse.urlencode(items) if items else ""


def _attr_text(value: AttrValue) -> str:
    """A user attribute's value as the attr= filter spells it: true/false, a number's repr, or the text."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _label_query(name: Optional[str], tags: Optional[Sequence[str]],
                 attrs: Optional[Mapping[str, AttrValue]]) -> JsonDict:
    """The name=, tag= and attr= filters of the job and experiment lists (docs/http.md)."""
    if isinstance(tags, str):
        tags = [tags]
    return {"name": name, "tag": ",".join(tags) if tags else None,
            "attr": Repeated(f"{key}:{_attr_text(value)}" for key, value in (attrs or {}).items()) or None}


def _matches(given: Any, stored: Any) -> bool:
    """Whether every field given is the stored one (the stored spec has every default filled in too)."""
    if isinstance(given, dict) and isinstance(stored, dict):
        return all(key in stored and _matches(value, stored[key]) for key, value in given.items())
    if isinstance(given, bool) or isinstance(stored, bool):
        return given is stored
    if isinstance(given, (int, float)) and isinstance(stored, (int, float)):
        return float(given) == float(stored)
    if isinstance(given, list) and isinstance(stored, list):
        return len(given) == len(stored) and all(_matches(a, b) for a, b in zip(given, stored))
    return given == stored


def _quote(identifier):
    return urllib.parse.quote(str(identifier), safe="")


def progress_bar(resource, stream=None, width=24):
    """Draws one line on stderr (or stream), redrawn in place, for a job resource: a bar of its
    progress.fraction, generation, evaluations, best and, while running, the eta. Usable as the progress
    callback of Client.wait; Client.wait(progress=True) uses it."""
    stream = stream or sys.stderr
    progress = resource.get("progress") or {}
    generation = progress.get("generation") or 0
    spec = resource.get("spec") or {}
    if "budget" not in spec and "policy_id" in spec:  # an evaluation job: no generations
        seeds = spec.get("seeds")
        what = f"evaluation on {len(seeds)} seeds" if isinstance(seeds, list) else "evaluation"
        stream.write(f"\r{what}: {resource.get('state', '')}   ")
        stream.flush()
        return
    budget = spec.get("budget") or {}
    generations = budget.get("generations")
    bar = ""
    fraction = progress.get("fraction")  # the daemon's: generations or evaluations, whichever binds
    if isinstance(fraction, (int, float)):
        filled = int(width * min(1.0, max(0.0, fraction)))
        bar = "[" + "#" * filled + " " * (width - filled) + "] "
    best = progress.get("best_fitness_m")
    line = (f"\r{bar}generation {generation}{'/' + str(generations) if generations else ''}"
            f"  evaluations {progress.get('evaluations') or 0}"
            f"  best {'-' if best is None else f'{best:.3f}'} m")
    if resource.get("state") == "running":
        eta = progress.get("eta_s")
        line += f"  eta {'-' if eta is None else str(round(eta)) + ' s'}"
    stream.write(line + "   ")
    stream.flush()


def experiment_progress_bar(experiment, stream=None, width=24):
    """The progress line of an experiment: a bar of its progress.fraction (the mean share of each job's
    budget done), its state and how many of its jobs ended."""
    stream = stream or sys.stderr
    jobs = experiment.get("jobs") or []
    done = sum(job.get("state") in FINAL_STATES for job in jobs)
    fraction = (experiment.get("progress") or {}).get("fraction")
    if not isinstance(fraction, (int, float)):
        fraction = done / len(jobs) if jobs else 0.0
    filled = int(width * min(1.0, max(0.0, fraction)))
    stream.write(f"\r[{'#' * filled}{' ' * (width - filled)}] {experiment.get('state', '')}"
                 f"  jobs {done}/{len(jobs)} ended   ")
    stream.flush()


def is_loopback_url(url):
    """True for a URL whose host is loopback: localhost, 127.0.0.0/8 as a dotted quad, or [::1]. The host
    is parsed, not matched as a prefix: 127.attacker.example is not loopback."""
    host = (urllib.parse.urlsplit(url).hostname or "").lower()
    if host in ("localhost", "::1"):
        return True
    try:
        return ipaddress.IPv4Address(host).is_loopback
    except ValueError:
        return False


def find_token(url, token=None, token_file=None):
    """The bearer token, first found of: token, token_file, $TENSEGRITY_TOKEN (the token itself),
    $TENSEGRITY_TOKEN_FILE, and the daemon's default file data/tensegrity.token in the working folder,
    the last for a loopback url only (a token made for a local daemon is never sent elsewhere); None if
    none."""
    def read(path):
        with open(path, encoding="utf-8") as f:
            return f.read().rstrip()

    if token is not None:
        return token or None
    if token_file:
        return read(token_file) or None
    if os.environ.get("TENSEGRITY_TOKEN"):
        return os.environ["TENSEGRITY_TOKEN"]
    if os.environ.get("TENSEGRITY_TOKEN_FILE"):
        return read(os.environ["TENSEGRITY_TOKEN_FILE"]) or None
    if is_loopback_url(url) and os.path.isfile(DEFAULT_TOKEN_FILE):
        return read(DEFAULT_TOKEN_FILE) or None
    return None


class EventStream:
    """GET /v1/events, read on a thread of its own: next(timeout_s) gives the next (event, data) pair,
    data parsed from JSON, or None when none came in time; closed is true once the stream ended. The
    stream's comment lines (its preamble, heartbeats) are skipped. Use it as a context manager."""

    def __init__(self, client: "Client", connect_timeout_s: float = 5.0):
        parts = urllib.parse.urlsplit(client.url)
        connection_type = http.client.HTTPSConnection if parts.scheme == "https" else http.client.HTTPConnection
        # The daemon sends a heartbeat every 15 s of silence: a read waits a little longer than that.
        self._connection = connection_type(parts.hostname, parts.port, timeout=connect_timeout_s)
        headers = {"Accept": "text/event-stream"}
        if client.token:
            headers["Authorization"] = "Bearer " + client.token
        try:
            self._connection.request("GET", (parts.path or "") + "/v1/events", headers=headers)
            reply = self._connection.getresponse()
        except (OSError, http.client.HTTPException) as error:
            self._connection.close()
            raise DaemonUnreachable(client.url, error) from None
        if reply.status != 200 or not reply.getheader("Content-Type", "").startswith("text/event-stream"):
            payload = reply.read()
            self._connection.close()
            try:
                problem = json.loads(payload)
            except ValueError:
                problem = {}
            raise ApiError(reply.status, problem if isinstance(problem, dict) else {}, "GET", "/v1/events")
        if self._connection.sock is not None:
            self._connection.sock.settimeout(30.0)
        self._reply = reply
        self._queue: queue.Queue = queue.Queue()
        self.closed = False
        self._thread = threading.Thread(target=self._read, name="tensegrity-events", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        event, data = "message", []
        try:
            while True:
                line = self._reply.readline()
                if not line:
                    break
                line = line.decode("utf-8").rstrip("\r\n")
                if not line:
                    if data:
                        self._queue.put((event, "\n".join(data)))
                    event, data = "message", []
                elif line.startswith(":"):
                    continue
                elif line.startswith("event:"):
                    event = line[6:].strip()
                elif line.startswith("data:"):
                    data.append(line[5:].removeprefix(" "))
        except (OSError, ValueError, AttributeError, http.client.HTTPException):
            pass  # the stream ended, or close() closed it under this read (http.client then trips on None)
        finally:
            self._queue.put(None)

    def next(self, timeout_s: Optional[float]) -> Optional[tuple[str, Any]]:
        """The next event as (name, data), or None when none came within timeout_s or the stream ended."""
        if self.closed:
            return None
        try:
            item = self._queue.get(timeout=timeout_s)
        except queue.Empty:
            return None
        if item is None:
            self.closed = True
            return None
        name, text = item
        try:
            return name, json.loads(text)
        except ValueError:
            return name, text

    def close(self) -> None:
        self.closed = True
        try:
            if self._connection.sock is not None:
                self._connection.sock.shutdown(2)
        except OSError:
            pass
        self._connection.close()

    def __enter__(self) -> "EventStream":
        return self

    def __exit__(self, *_exc: Any) -> None:
        self.close()


class Client:
    """The daemon at url (else $TENSEGRITY_URL, else http://127.0.0.1:8080), sending the bearer token found
    by find_token (token, token_file, $TENSEGRITY_TOKEN, $TENSEGRITY_TOKEN_FILE, data/tensegrity.token for a
    loopback url) when there is one; the token is looked up once, here. timeout_s bounds each request."""

    def __init__(self, url=None, token=None, timeout_s=120.0, token_file=None):
        self.url = (url or os.environ.get("TENSEGRITY_URL") or DEFAULT_URL).rstrip("/")
        self.token = find_token(self.url, token, token_file)
        self.timeout_s = timeout_s
        # Whether wait() and wait_experiment() follow GET /v1/events (else they poll).
        self.use_events = True

    # ---- the one request function --------------------------------------------------------------

    def request(self, method, path, body=None, query=None, text=False):
        """Sends one request; returns the parsed JSON reply, or its text when text is true.

        body is sent as JSON (a POST without one sends Content-Length: 0); query is a dict of query
        parameters (None values left out)."""
        full_path = path + _query(query or {})
        data = None if body is None else json.dumps(body).encode("utf-8")
        if data is None and method in ("POST", "PUT", "PATCH"):
            data = b""
        req = urllib.request.Request(self.url + full_path, data=data, method=method)
        if body is not None:
            req.add_header("Content-Type", "application/json")
        req.add_header("Accept", "text/csv, application/json" if text else "application/json")
        if self.token:
            req.add_header("Authorization", "Bearer " + self.token)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout_s) as reply:
                payload = reply.read()
        except urllib.error.HTTPError as error:
            raise self._api_error(error, method, full_path) from None
        except urllib.error.URLError as error:
            raise DaemonUnreachable(self.url, error.reason) from None
        except (ConnectionError, TimeoutError) as error:  # reset, or a timeout while reading the reply
            raise DaemonUnreachable(self.url, error) from None
        if text:
            return payload.decode("utf-8")
        return json.loads(payload) if payload else None

    @staticmethod
    def _api_error(error, method, path):
        payload = error.read()
        try:
            problem = json.loads(payload)
            if not isinstance(problem, dict):
                raise ValueError("not an object")
        except ValueError:
            problem = {"title": error.reason or "", "detail": payload.decode("utf-8", "replace")[:500]}
        problem.setdefault("status", error.code)
        return ApiError(error.code, problem, method, path)

    def _pages(self, path, key, query):
        """Every item of a paged list, following next_page_token."""
        query = dict(query)
        while True:
            page = self.request("GET", path, query=query)
            yield from page.get(key) or []
            token = page.get("next_page_token")
            if not token:
                return
            query["page_token"] = token

    def _wait(self, get, is_done, timeout_s, poll_s, progress, default_bar, relevant=None):
        """Waits until is_done(get()) and returns that resource; progress is None/False, True (default_bar
        on stderr) or a callable given each resource seen. Follows GET /v1/events when it can (relevant
        (event, data) says which events call for a new get(); None: every event's data is the resource),
        else, or once the stream fails, polls every poll_s. Raises TimeoutError after timeout_s (None: no
        limit)."""
        draw = default_bar if progress is True else (progress or None)
        deadline = None if timeout_s is None else time.monotonic() + timeout_s

        def remaining(limit):
            return limit if deadline is None else max(0.0, min(limit, deadline - time.monotonic()))

        def timed_out(resource):
            if deadline is not None and time.monotonic() >= deadline:
                raise TimeoutError(f"still not done after {timeout_s} s: {resource.get('state', '')}")

        stream = None
        if self.use_events:
            try:
                stream = EventStream(self, connect_timeout_s=min(5.0, self.timeout_s))
            except (ApiError, DaemonUnreachable):
                stream = None  # e.g. 503: too many streams open; poll instead
        try:
            # Opened before the first read, the stream misses no change after it.
            resource = get()
            while True:
                if draw:
                    draw(resource)
                if is_done(resource):
                    return resource
                timed_out(resource)
                if stream is not None and not stream.closed:
                    got = stream.next(remaining(1.0))
                    if got is None:
                        if stream.closed:
                            resource = get()  # the stream ended: poll from here on
                        continue
                    event, data = got
                    if event == "resync":
                        resource = get()
                    elif relevant is not None:
                        if relevant(event, data):
                            resource = get()
                        else:
                            continue
                    elif isinstance(data, dict) and str(data.get("id")) == str(resource.get("id")):
                        resource = get() if data.get("state") in FINAL_STATES or data.get("state") == "deleted" else data
                    else:
                        continue
                else:
                    time.sleep(remaining(poll_s))
                    resource = get()
        finally:
            if stream is not None:
                stream.close()
            if progress is True:
                sys.stderr.write("\n")
                sys.stderr.flush()

    # ---- jobs ----------------------------------------------------------------------------------

    def submit(self, spec: JsonDict, if_exists: Optional[Literal["load", "error"]] = None) -> JsonDict:
        """POST /v1/jobs: submits a job spec (a dict); returns the job resource (state queued).

        if_exists (the spec needs a "name"): "load" returns the newest job of that name when every field
        the spec gives equals the stored spec's (which has the defaults filled in), and raises
        AlreadyExists when it differs; "error" raises AlreadyExists when a job of that name exists.
        None submits in any case."""
        if if_exists is not None:
            existing = self._existing("jobs", spec, if_exists)
            if existing is not None:
                if not _matches(spec, existing.get("spec") or {}):
                    raise AlreadyExists(f"job {existing['id']} is named {spec['name']!r} with another spec",
                                        existing)
                return existing
        return self.request("POST", "/v1/jobs", spec)

    def _existing(self, what: str, request: JsonDict, if_exists: str) -> Optional[JsonDict]:
        """The newest job or experiment named as `request` is, for if_exists; None when there is none."""
        if if_exists not in ("load", "error"):
            raise ValueError("if_exists must be 'load', 'error' or None")
        name = request.get("name")
        if not name:
            raise ValueError("if_exists needs the request's name")
        page = self.request("GET", f"/v1/{what}", query={"name": name, "limit": 1})
        found = page.get(what) or []
        if not found:
            return None
        existing = self.job(found[0]["id"]) if what == "jobs" else self.experiment(found[0]["id"])
        if if_exists == "error":
            raise AlreadyExists(f"{what[:-1]} {existing['id']} is already named {name!r}", existing)
        return existing

    def job(self, job_id):
        """GET /v1/jobs/{id}: spec, state, progress (and an evaluation job's results and summary)."""
        return self.request("GET", f"/v1/jobs/{_quote(job_id)}")

    def jobs(self, status: Optional[str] = None, limit: Optional[int] = None, page_token: Optional[str] = None,
             name: Optional[str] = None, tags: Optional[Sequence[str]] = None,
             attrs: Optional[Mapping[str, AttrValue]] = None) -> JsonDict:
        """GET /v1/jobs: one page, {"jobs": [...], "next_page_token"}; status is a state or a
        comma-separated list of states; name, tags (all must match) and attrs (user attributes, all must
        match) narrow the list on the daemon."""
        return self.request("GET", "/v1/jobs", query={"status": status, "limit": limit, "page_token": page_token,
                                                      **_label_query(name, tags, attrs)})

    def iter_jobs(self, status: Optional[str] = None, page_size: Optional[int] = None, name: Optional[str] = None,
                  tags: Optional[Sequence[str]] = None,
                  attrs: Optional[Mapping[str, AttrValue]] = None) -> Iterator[JsonDict]:
        """Every job (newest first), page after page, narrowed as in jobs()."""
        return self._pages("/v1/jobs", "jobs", {"status": status, "limit": page_size,
                                                **_label_query(name, tags, attrs)})

    def find_jobs(self, name: Optional[str] = None, tags: Optional[Sequence[str]] = None,
                  attrs: Optional[Mapping[str, AttrValue]] = None, status: Optional[str] = None) -> list[JsonDict]:
        """Every job (newest first) with this name, all these tags and all these user attributes
        ({"owner": "ana", "lr": 0.1}), filtered by the daemon."""
        return list(self.iter_jobs(status=status, page_size=1000, name=name, tags=tags, attrs=attrs))

    def jobs_df(self, status: Optional[str] = None, name: Optional[str] = None,
                tags: Optional[Sequence[str]] = None, attrs: Optional[Mapping[str, AttrValue]] = None) -> Any:
        """The jobs of find_jobs as a table, one row per job: id, name, kind, state, tags, generation,
        evaluations, best_fitness_m, eta_s, created_at, updated_at and one attr.KEY column per user
        attribute; a DataFrame with pandas, else a list of frames.JobRecord."""
        records = []
        for job in self.find_jobs(name=name, tags=tags, attrs=attrs, status=status):
            spec = job.get("spec") or {}
            progress = job.get("progress") or {}
            record = {"id": job.get("id"), "name": job.get("name"), "kind": job.get("kind"),
                      "state": job.get("state"), "tags": list(spec.get("tags") or []),
                      "generation": progress.get("generation"), "evaluations": progress.get("evaluations"),
                      "best_fitness_m": progress.get("best_fitness_m"), "eta_s": progress.get("eta_s"),
                      "created_at": job.get("created_at"), "updated_at": job.get("updated_at")}
            for key, value in (spec.get("user_attrs") or {}).items():
                record["attr." + key] = value
            records.append(record)
        return frames.to_frame(records)

    def job_csv(self, job_id):
        """GET /v1/jobs/{id}?format=csv: an evaluation job's results as CSV text (one row per level and
        seed)."""
        return self.request("GET", f"/v1/jobs/{_quote(job_id)}", query={"format": "csv"}, text=True)

    # Rows of one history page (the daemon's default; it sends at most 100,000).
    HISTORY_PAGE_ROWS = 10000

    def history(self, job_id, after=None):
        """GET /v1/jobs/{id}/history: the per-generation rows as dicts (generations after `after`), page
        after page."""
        rows = []
        while True:
            page = self.request("GET", f"/v1/jobs/{_quote(job_id)}/history",
                                query={"after": after, "limit": self.HISTORY_PAGE_ROWS})
            rows.extend(page["history"])
            if page.get("next_after") is None:
                return rows
            after = page["next_after"]

    def history_csv(self, job_id, after=None):
        """GET /v1/jobs/{id}/history?format=csv: the daemon's CSV text, header row first, page after page
        (a page with fewer rows than asked is the last)."""
        text = ""
        while True:
            page = self.request("GET", f"/v1/jobs/{_quote(job_id)}/history",
                                query={"after": after, "format": "csv", "limit": self.HISTORY_PAGE_ROWS}, text=True)
            header, _, body = page.partition("\n")
            text = text or header + "\n"
            text += body
            rows = body.splitlines()
            if len(rows) < self.HISTORY_PAGE_ROWS:
                return text
            after = int(rows[-1].split(",", 1)[0])

    def history_df(self, job_id: Union[str, int]) -> Any:
        """The job's history (one row per committed generation: generation, evaluations, best_m,
        best_so_far_m, mean_m, ...) as a DataFrame with numeric dtypes when pandas is importable, else a
        list of frames.HistoryRecord (numbers as int or float, null as None)."""
        rows = self.history(job_id)
        columns = list(rows[0]) if rows else ["generation", "evaluations", "best_m", "best_so_far_m", "mean_m",
                                              "median_m", "worst_m", "wall_s"]
        return frames.to_frame(rows, columns)

    def plot_history(self, job: Any, ax: Any = None) -> Any:
        """The learning curve of a job (its id, or a history_df frame) on ax (a new figure's axes when
        None); returns the matplotlib Axes. Needs matplotlib (pip install 'tensegrity-client[plot]')."""
        return plots.plot_history(self, job, ax)

    def events(self, job_id, after=None):
        """GET /v1/jobs/{id}/events: the job's event log (dicts with id, at, kind, message), oldest first;
        every event after event id `after`, page after page."""
        query = {"after": after, "limit": 1000}
        events = []
        while True:
            page = self.request("GET", f"/v1/jobs/{_quote(job_id)}/events", query=query)
            events.extend(page["events"])
            if page.get("next_after") is None:
                return events
            query["after"] = page["next_after"]

    def population(self, job_id):
        """GET /v1/jobs/{id}/population: the current population(s) with fitness."""
        return self.request("GET", f"/v1/jobs/{_quote(job_id)}/population")

    def best(self, job_id):
        """GET /v1/jobs/{id}/best: the job's best policy so far."""
        return self.request("GET", f"/v1/jobs/{_quote(job_id)}/best")

    def pause(self, job_id):
        """POST /v1/jobs/{id}/pause; returns the job (409 ApiError unless queued, running or interrupted)."""
        return self.request("POST", f"/v1/jobs/{_quote(job_id)}/pause")

    def resume(self, job_id):
        """POST /v1/jobs/{id}/resume: a paused or interrupted job is queued again."""
        return self.request("POST", f"/v1/jobs/{_quote(job_id)}/resume")

    def cancel(self, job_id):
        """POST /v1/jobs/{id}/cancel: ends the job for good; its history and best stay."""
        return self.request("POST", f"/v1/jobs/{_quote(job_id)}/cancel")

    def extend(self, job_id, generations=None, evaluations=None):
        """POST /v1/jobs/{id}/extend: ADDS generations and/or evaluations to the budget."""
        body = {key: value for key, value in (("generations", generations), ("evaluations", evaluations))
                if value is not None}
        return self.request("POST", f"/v1/jobs/{_quote(job_id)}/extend", body)

    def delete(self, job_id):
        """DELETE /v1/jobs/{id} (409 ApiError while it runs); returns {"id", "deleted": true}."""
        return self.request("DELETE", f"/v1/jobs/{_quote(job_id)}")

    def wait(self, job_id: Union[str, int], timeout_s: Optional[float] = None, poll_s: float = 0.5,
             progress: Progress = None) -> JsonDict:
        """Waits until the job is completed, failed or cancelled and returns it (check its "state").

        Follows the daemon's event stream (GET /v1/events) and falls back to polling every poll_s when the
        stream is unavailable (too many open, a proxy in the way) or ends. progress: True draws a progress
        bar on stderr; a callable is called with each job resource seen. Raises TimeoutError after
        timeout_s seconds (None: wait for ever)."""
        return self._wait(lambda: self.job(job_id), lambda job: job.get("state") in FINAL_STATES, timeout_s,
                          poll_s, progress, progress_bar)

    # ---- policies ------------------------------------------------------------------------------

    def policies(self, job_id=None, sort=None, limit=None, page_token=None):
        """GET /v1/policies: one page, {"policies": [...], "next_page_token"}; sort is -created_at or
        -fitness."""
        return self.request("GET", "/v1/policies",
                            query={"job_id": job_id, "sort": sort, "limit": limit, "page_token": page_token})

    def iter_policies(self, job_id=None, sort=None, page_size=None):
        """Every policy, page after page."""
        return self._pages("/v1/policies", "policies", {"job_id": job_id, "sort": sort, "limit": page_size})

    def policy(self, policy_id):
        """GET /v1/policies/{id}: cables, genome, provenance and fitness."""
        return self.request("GET", f"/v1/policies/{_quote(policy_id)}")

    def import_policy(self, policy):
        """POST /v1/policies: stores a policy given by its cables or genome; returns the stored policy."""
        return self.request("POST", "/v1/policies", policy)

    def evaluate(self, policy_id, request=None, *, condition=None, episode=None, seeds=None, **extra):
        """POST /v1/policies/{id}/evaluate: queues an evaluation job and returns it (wait() for its
        results). request is the whole body as a dict; condition, episode, seeds and any other keyword
        (e.g. count=, sweep=, task= for what the fitness measures) are added to it as given."""
        body = dict(request or {})
        body.update({key: value for key, value in
                     dict(extra, condition=condition, episode=episode, seeds=seeds).items() if value is not None})
        return self.request("POST", f"/v1/policies/{_quote(policy_id)}/evaluate", body)

    def test(self, policy_id, seeds=None, start_jitter_m=None):
        """POST /v1/policies/{id}/test: the policy's held-out test, {"policy_id", "test", "stored"}: the
        stored one when it is that one, else computed (the call waits for its episodes) and stored when
        the policy has none yet. seeds and start_jitter_m default to its job's test block."""
        body = {key: value for key, value in (("seeds", seeds), ("start_jitter_m", start_jitter_m))
                if value is not None}
        return self.request("POST", f"/v1/policies/{_quote(policy_id)}/test", body)

    def trajectory(self, policy_id, fps=None, condition=None, episode=None, seed=None, **query):
        """GET /v1/policies/{id}/trajectory: the frames of one episode (a dict; DESIGN.md §12).
        condition is a dict or a shorthand ("noise:0.1"); episode a dict; more query keys pass through."""
        query.update(fps=fps, condition=condition, episode=episode, seed=seed)
        as_text = query.get("format") not in (None, "json")
        return self.request("GET", f"/v1/policies/{_quote(policy_id)}/trajectory", query=query, text=as_text)

    def trajectory_csv(self, policy_id, fps=None, condition=None, episode=None, seed=None):
        """The trajectory as CSV text (?format=csv: one row per frame)."""
        return self.trajectory(policy_id, fps, condition, episode, seed, format="csv")

    # ---- experiments ---------------------------------------------------------------------------

    def create_experiment(self, request: Optional[JsonDict] = None, *, name: Optional[str] = None,
                          base: Optional[JsonDict] = None, vary: Optional[JsonDict] = None,
                          arms: Optional[list[JsonDict]] = None, runs: Optional[int] = None,
                          tags: Optional[Sequence[str]] = None, user_attrs: Optional[Mapping[str, AttrValue]] = None,
                          if_exists: Optional[Literal["load", "error"]] = None, **extra: Any) -> JsonDict:
        """POST /v1/experiments {name, tags, user_attrs, base: job spec, vary: {"dotted.field": [values]} |
        arms: [{"name", "set": {...}}], runs}; returns the experiment (its jobs are ordinary jobs, queued).

        if_exists (needs a name): "load" returns the newest experiment of that name when its request (base,
        vary or arms, runs, tags, user_attrs) is this one, else raises AlreadyExists; "error" raises
        AlreadyExists when one of that name exists; None creates it in any case."""
        body = dict(request or {})
        body.update({key: value for key, value in
                     dict(extra, name=name, base=base, vary=vary, arms=arms, runs=runs, tags=tags,
                          user_attrs=user_attrs).items() if value is not None})
        if "tags" in body:
            body["tags"] = list(body["tags"])
        if if_exists is not None:
            existing = self._existing("experiments", body, if_exists)
            if existing is not None:
                if not _same_experiment(body, existing):
                    raise AlreadyExists(f"experiment {existing['id']} is named {body['name']!r} with another "
                                        "request", existing)
                return existing
        return self.request("POST", "/v1/experiments", body)

    def experiment(self, experiment_id):
        """GET /v1/experiments/{id}: its jobs with their states and the summary per arm and between arms."""
        return self.request("GET", f"/v1/experiments/{_quote(experiment_id)}")

    def experiments(self, limit: Optional[int] = None, page_token: Optional[str] = None, name: Optional[str] = None,
                    tags: Optional[Sequence[str]] = None, attrs: Optional[Mapping[str, AttrValue]] = None) -> JsonDict:
        """GET /v1/experiments: one page, {"experiments": [...], "next_page_token"}, narrowed by name, tags
        and user attributes (all must match) as in jobs()."""
        return self.request("GET", "/v1/experiments", query={"limit": limit, "page_token": page_token,
                                                             **_label_query(name, tags, attrs)})

    def iter_experiments(self, page_size: Optional[int] = None, name: Optional[str] = None,
                         tags: Optional[Sequence[str]] = None,
                         attrs: Optional[Mapping[str, AttrValue]] = None) -> Iterator[JsonDict]:
        """Every experiment, page after page, narrowed as in experiments()."""
        return self._pages("/v1/experiments", "experiments", {"limit": page_size, **_label_query(name, tags, attrs)})

    def find_experiments(self, name: Optional[str] = None, tags: Optional[Sequence[str]] = None,
                         attrs: Optional[Mapping[str, AttrValue]] = None) -> list[JsonDict]:
        """Every experiment (newest first, list items) with this name, all these tags and attributes."""
        return list(self.iter_experiments(page_size=1000, name=name, tags=tags, attrs=attrs))

    def experiment_df(self, experiment_id: Union[str, int],
                      table: Literal["curves", "runs", "comparisons", "test_comparisons"] = "curves") -> Any:
        """One of the experiment's tidy tables (experiment_csv) as a DataFrame with numeric dtypes when
        pandas is importable, else a list of records (frames.CurveRecord for curves) with numbers parsed.
        curves: one row per arm, run and generation; runs: one per run; comparisons: one per pair of arms."""
        text = self.experiment_csv(experiment_id, table=table)
        return frames.to_frame(frames.read_records(text), frames.csv_header(text))

    def plot_experiment(self, experiment_id: Union[str, int], ax: Any = None, x: str = "evaluations",
                        band: str = "se") -> Any:
        """Each arm's mean best-so-far with its SE band (band="ci95": 95 % CI) against evaluations (or
        x="generations") on ax (a new figure's axes when None); returns the matplotlib Axes. Needs
        matplotlib (pip install 'tensegrity-client[plot]')."""
        return plots.plot_experiment(self, str(experiment_id), ax, x=x, band=band)

    def experiment_csv(self, experiment_id, table=None):
        """GET /v1/experiments/{id}?format=csv: the tidy CSV text (table: "curves", "runs",
        "comparisons", one row per pair of arms with the columns of summary.comparisons (training
        fitness), or "test_comparisons", the same on the held-out test means (summary.test); None: the
        daemon's default, "curves")."""
        return self.request("GET", f"/v1/experiments/{_quote(experiment_id)}",
                            query={"format": "csv", "table": table}, text=True)

    def delete_experiment(self, experiment_id):
        """DELETE /v1/experiments/{id} (409 ApiError while one of its jobs runs)."""
        return self.request("DELETE", f"/v1/experiments/{_quote(experiment_id)}")

    def pause_experiment(self, experiment_id):
        """POST /v1/experiments/{id}/pause: pauses every job of it that can be paused; returns it."""
        return self.request("POST", f"/v1/experiments/{_quote(experiment_id)}/pause")

    def resume_experiment(self, experiment_id):
        """POST /v1/experiments/{id}/resume: queues its paused (and interrupted) jobs again."""
        return self.request("POST", f"/v1/experiments/{_quote(experiment_id)}/resume")

    def cancel_experiment(self, experiment_id):
        """POST /v1/experiments/{id}/cancel: cancels its unfinished jobs."""
        return self.request("POST", f"/v1/experiments/{_quote(experiment_id)}/cancel")

    def wait_experiment(self, experiment_id: Union[str, int], timeout_s: Optional[float] = None,
                        poll_s: float = 1.0, progress: Progress = None) -> JsonDict:
        """Waits until the experiment is completed, failed or cancelled (none of its jobs queued, running
        or paused) and returns it, with its final summary. Follows GET /v1/events (reading the experiment
        again when one of its jobs changes state, and for progress at most every poll_s on a generation),
        else polls every poll_s. progress and timeout_s as in wait()."""

        def done(experiment):
            if "state" in experiment:
                return experiment["state"] in FINAL_STATES
            jobs = experiment.get("jobs") or []
            return bool(jobs) and all(job.get("state") in FINAL_STATES for job in jobs)

        job_ids: set[str] = set()
        last_get = [0.0]

        def get():
            experiment = self.experiment(experiment_id)
            job_ids.update(str(job.get("job_id")) for job in experiment.get("jobs") or [])
            last_get[0] = time.monotonic()
            return experiment

        def relevant(event, data):
            if not isinstance(data, dict) or str(data.get("id")) not in job_ids:
                return False
            return event == "job" or (progress and time.monotonic() - last_get[0] >= poll_s)

        return self._wait(get, done, timeout_s, poll_s, progress, experiment_progress_bar, relevant)

    # ---- operations ----------------------------------------------------------------------------

    def health(self):
        """GET /healthz: {"status": "ok" | "degraded", ...}; needs no token."""
        return self.request("GET", "/healthz")

    def metrics(self):
        """GET /metrics: the Prometheus text."""
        return self.request("GET", "/metrics", text=True)

    def backup(self, path):
        """POST /v1/backup: writes a consistent copy of the database to path ON THE DAEMON'S MACHINE
        (absolute, ending in .db, not existing yet); returns {"path", "size_bytes"}."""
        return self.request("POST", "/v1/backup", {"path": path})

    def openapi(self):
        """GET /v1/openapi.json: the API document."""
        return self.request("GET", "/v1/openapi.json")


def _same_experiment(request: JsonDict, existing: JsonDict) -> bool:
    """Whether a stored experiment is the one `request` asks for: its base, vary or arms, runs and labels."""
    given_arms = [{"name": arm.get("name"), "set": arm.get("set") or {}} for arm in request.get("arms") or []]
    return (request.get("base") == existing.get("base") and request.get("vary") == existing.get("vary")
            and (not given_arms or given_arms == existing.get("arms"))
            and request.get("runs", 1) == existing.get("runs")
            and list(request.get("tags") or []) == list(existing.get("tags") or [])
            and dict(request.get("user_attrs") or {}) == dict(existing.get("user_attrs") or {}))


def read_csv(text: str, numbers: bool = True) -> list[dict[str, Any]]:
    """The rows of a CSV reply as dicts; no pandas needed. Numbers are int or float (an empty cell None)
    except in identifier columns (id, job_id, arm, name, ...: frames.TEXT_COLUMNS); numbers=False gives
    every cell as its text, as before version 0.1.0 of the package did by default."""
    if not numbers:
        import csv
        import io
        return list(csv.DictReader(io.StringIO(text)))
    return frames.read_records(text)
