"""Health, version and the model presets."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel, Field

from gaitcore import CompassGait, __version__

router = APIRouter(tags=["meta"])


class Health(BaseModel):
    status: str = Field(examples=["ok"])


class Version(BaseModel):
    version: str = Field(examples=[__version__])


class ModelParameters(BaseModel):
    leg_mass: float = Field(gt=0, description="mass of each leg [kg]")
    leg_length: float = Field(gt=0, description="leg length [m]")
    leg_com_from_foot: float = Field(gt=0, description="foot to leg COM [m], < leg_length")
    leg_inertia: float = Field(ge=0, description="leg inertia about its COM [kg·m²]")
    hip_mass: float = Field(ge=0, description="point mass at the hip [kg]")
    gravity: float = Field(gt=0, description="gravitational acceleration [m/s²]")


class Preset(BaseModel):
    name: str
    description: str
    parameters: ModelParameters


PRESETS = {
    "seed": ("Two uniform rods, no hip mass (the seed notes' walker).", CompassGait.seed),
    "goswami": ("Point-mass legs and a 10 kg hip (Goswami et al. 1998, Drake).",
                CompassGait.goswami),
}


@router.get("/health", response_model=Health)
def health() -> Health:
    return Health(status="ok")


@router.get("/version", response_model=Version)
def version() -> Version:
    return Version(version=__version__)


@router.get("/presets", response_model=list[Preset])
def presets() -> list[Preset]:
    return [Preset(name=name, description=text, parameters=ModelParameters(**make().to_dict()))
            for name, (text, make) in PRESETS.items()]
