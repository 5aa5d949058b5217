"""What every plugin has, whatever its family (contact, joint, tendon).

A plugin is finished when it is constructed: its constructor is given everything it needs
(the hand model, its annotation, where its coordinates sit) and there is no later binding step.
The three families then speak one vocabulary, described in ``docs/plugins.md``:

* ``name`` (its registry name) and ``batched`` (whether its methods broadcast over a batch
  of configurations, see :mod:`underact.kinematics`);
* its **own coordinates**: ``n_coords``, :meth:`Plugin.coordinate_labels`,
  :meth:`Plugin.coordinate_units` and their bounds :meth:`Plugin.limits` (a joint's angles or
  flexure modes, a contact's position along its pad; a tendon route has none);
* :meth:`Plugin.frames`, the Pinocchio frames it reads (every kinematic state evaluates
  exactly the frames the grasp's plugins declare);
* :meth:`Plugin.describe`, one line for people (``underact info``, reports).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class Plugin(ABC):
    """Base of contact models, joint plugins and tendon routes.

    Class attributes:
        name: Registry name.
        batched: Whether the plugin's methods also accept a batch (a leading axis).
        n_coords: Number of coordinates the plugin adds to the grasp (an instance may set
            its own, as a flexure does from its number of modes).
    """

    name: ClassVar[str]
    batched: ClassVar[bool] = False
    n_coords: int = 0

    def coordinate_labels(self) -> list[str]:
        """Labels of the plugin's own coordinates (``n_coords`` of them)."""
        return []

    def coordinate_units(self) -> list[str]:
        """Unit dimension (``angle`` or ``length``) of each of its own coordinates."""
        return []

    def limits(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of its own coordinates (``±inf`` where none)."""
        return np.full(self.n_coords, -np.inf), np.full(self.n_coords, np.inf)

    def frames(self) -> list[int]:
        """Pinocchio frames the plugin reads (none by default)."""
        return []

    @abstractmethod
    def describe(self) -> str:
        """One line saying what this plugin instance is, with its numbers and units."""
