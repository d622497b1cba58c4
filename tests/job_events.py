"""Reading a job's server-sent events in the API tests."""

import json


def events(client, job_id, stop_after=None):
    """The job's server-sent events, parsed; stop after an event of type ``stop_after``."""
    out = []
    with client.stream("GET", f"/api/jobs/{job_id}/events") as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        for line in stream.iter_lines():
            if line.startswith("data:"):
                out.append(json.loads(line[len("data:"):]))
                if out[-1]["type"] == stop_after:
                    break
    return out
