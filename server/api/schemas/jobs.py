"""Jobs: long simulations and limit-cycle searches with progress, cancel and a time limit."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

from gaitcore.hybrid.simulate import MAX_STEPS
from server.api.schemas.limit_cycle import LimitCycleRequest
from server.api.schemas.simulate import SimulateRequest

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled", "interrupted"]
JobKind = Literal["simulate", "limit_cycle", "library", "plan_execute", "bifurcation", "basin",
                  "shape_sweep", "gait_optimize"]
EventType = Literal["queued", "started", "progress", "succeeded", "failed", "cancelled",
                    "interrupted"]

TimeLimit = Field(None, gt=0.0, le=86_400.0,
                  description="wall-clock limit [s]; default and maximum: the server's "
                              "job time limit (GET /api/jobs/limits)")


class SimulateJobRequest(SimulateRequest):
    """As POST /api/simulate, with up to 10 000 steps."""

    steps: int = Field(10, ge=1, le=MAX_STEPS, description="foot strikes to simulate")
    time_limit: float | None = TimeLimit


class LimitCycleJobRequest(LimitCycleRequest):
    """As POST /api/limit-cycle, with up to 200 Newton iterations."""

    max_iterations: int = Field(30, ge=1, le=200)
    time_limit: float | None = TimeLimit


class JobProgress(BaseModel):
    unit: str = Field(description="'steps' (simulate, plan execution), 'evaluations' "
                                  "(return-map calls), 'primitives' (library build), "
                                  "'slopes' (bifurcation diagram), 'states' (basin) or "
                                  "'shapes' (shape sweep)")
    done: int = Field(description="steps completed / return-map evaluations started / "
                                  "primitives analysed / slopes walked / grid states walked "
                                  "/ shapes analysed")
    total: int | None = Field(description="steps asked for; null when not known ahead")
    fraction: float | None = Field(description="done / total, when total is known")
    t: float | None = Field(description="simulated time reached [s]")
    elapsed: float = Field(description="wall-clock time since the job started [s]")


class JobInfo(BaseModel):
    id: str
    kind: JobKind
    status: JobStatus
    message: str = Field(description="what happened; for a failed job, why")
    created_at: float = Field(description="Unix time [s]")
    started_at: float | None
    finished_at: float | None
    time_limit: float = Field(description="[s]")
    progress: JobProgress | None
    result_id: str | None = Field(description="GET /api/results/{result_id}.json or .csv "
                                              "once succeeded, or once cancelled when "
                                              "``partial``")
    result_status: str | None = Field(description="the computation's own status "
                                                  "('steps_done', 'fell', 'converged', …; "
                                                  "'cancelled' for a partial result)")
    partial: bool = Field(False, description="a cancelled job that kept what it had "
                                             "computed before it stopped (a basin's walked "
                                             "blocks, a shape sweep's analysed rows): "
                                             "result_id holds it, marked partial")


class JobEvent(BaseModel):
    """One server-sent event of GET /api/jobs/{id}/events (``data:`` is this JSON)."""

    seq: int = Field(description="1, 2, 3, … in order; also the SSE event id")
    type: EventType
    job: JobInfo


class JobLimits(BaseModel):
    workers: int = Field(description="jobs that run at the same time")
    max_active_jobs: int = Field(description="queued + running jobs accepted at once")
    max_retained_jobs: int = Field(description="finished jobs kept")
    time_limit: float = Field(description="default and largest job time limit [s]")
