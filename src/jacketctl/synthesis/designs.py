"""``design.loop(tau)``: the closed loop of a design, without an upward import.

The designs of this layer (:class:`~jacketctl.synthesis.sfc.SFCDesign`,
:class:`~jacketctl.synthesis.ddsfc.DDSFCDesign`,
:class:`~jacketctl.synthesis.lkf.ConditionDesign`) hold a gain K (n,) and, when designed
from a :class:`~jacketctl.model.platform.Platform`, that platform. The closed loop
(:class:`jacketctl.controllers.loop.ClosedLoop`) lives in a higher layer (it needs the
simulation and the controller laws), so this layer cannot import it. Instead the loop is
built by a *factory* registered here: the root package ``jacketctl/__init__`` (the
composition root, which may import every layer) registers one at import, a function that
imports :mod:`jacketctl.controllers.loop` only when ``.loop`` is called. Since importing any
module of the package imports the root package first, the factory is always there.

Standard library only: the root package imports this module at ``import jacketctl``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["LoopDesign", "register_loop_factory", "loop_factory"]

_FACTORY: list[Callable[..., Any]] = []


def register_loop_factory(factory: Callable[..., Any]) -> None:
    """Register ``factory(design, tau, platform)`` -> ClosedLoop (replaces any earlier one)."""
    if not callable(factory):
        raise ValueError(f"loop factory: expected a callable, got {type(factory).__name__}")
    _FACTORY[:] = [factory]


def loop_factory() -> Callable[..., Any]:
    """The registered factory; RuntimeError when none is (cannot happen after ``import
    jacketctl``, which every import of the package performs)."""
    if not _FACTORY:
        raise RuntimeError("no closed-loop factory registered (import jacketctl first)")
    return _FACTORY[0]


class LoopDesign:
    """Mixin of the designs: ``.loop(tau)``, the :class:`jacketctl.ClosedLoop` of the gain.

    The design class provides ``gain`` (n,) and may provide ``platform`` (the
    :class:`~jacketctl.model.platform.Platform` it was designed for, or None) and ``tau``
    (its design delay, s).
    """

    __slots__ = ()

    def loop(self, tau: float | None = None, platform: Any = None) -> Any:
        """The closed loop of this design's gain at the actuator delay ``tau`` (s).

        Parameters
        ----------
        tau : float or None
            Actuator delay, s (>= 0). None: the design's own delay (DDSFC and the delay
            conditions); an SFC design (delay-free) needs it given.
        platform : Platform, Preset, preset name or None
            The plant; None: the platform the design was made for (designs made from bare
            matrices A, B, D have none and need it given).

        Returns
        -------
        jacketctl.ClosedLoop
        """
        return loop_factory()(self, tau, platform)
