"""A small pydantic model for the tests of the ``pydantic-schema`` directive only
(tests/test_docs_build.py); no page of the documentation renders it."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class ExampleFloor(BaseModel):
    """One output floor."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(description="label of the floor")
    shape: tuple[float, float] = Field(description="mode shapes at the floor, one per mode")


class ExampleSchema(BaseModel):
    """An example file: a delay, a kind and floors."""

    model_config = ConfigDict(extra="forbid")

    tau_s: float = Field(0.02, gt=0, description="actuator delay, s")
    kind: Literal["regular", "jonswap"] = Field("regular", description="sea state kind")
    seed: int | None = Field(None, description="random seed (None: fixed phases)")
    floors: list[ExampleFloor] = Field(description="output floors")
