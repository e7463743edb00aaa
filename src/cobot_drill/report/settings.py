"""What the reproduction report runs: :class:`ReproduceConfig`, full or ``quick`` (CI)."""

from __future__ import annotations

import dataclasses

from cobot_drill.identification import SweepConfig
from cobot_drill.identification.payload import STIFFNESS_FREQS_HZ
from cobot_drill.identification.sensitivity import STIFFNESS_SCALES, TOOL_EXTRA_KG
from cobot_drill.validation.empirical import DEFAULT_MASSES

#: The task's poses of the quick report: the drive's start, θ_nom, the outer holes and the least
#: favourable poses of the full map (41 poses) for iiwa7 and for iiwa7_physical.
QUICK_TASK_POSES = (
    "drive -95 mm",
    "drive +0 mm",
    "hole y=-0.15",
    "hole y=+0.15",
    "grid dx=-95 dy=+150 dz=+50 mm",
    "grid dx=+30 dy=+0 dz=+50 mm",
)


@dataclasses.dataclass(frozen=True)
class ReproduceConfig:
    """What to run. ``quick`` (CI): coarse sweep and grids, one trial per set."""

    quick: bool = False
    seed: int = 0
    reps: int = 4  # trials per set
    grid_n: int = 200  # grid points per axis of the analytic maps
    # The simulated boundary's masses [kg] (the paper's four corners, k_eq = 17000 N/m), the pole
    # comparison's masses [kg], and whether the paper-ideal scenario adds its soft case (k_e = 0).
    boundary_masses: tuple[float, ...] = DEFAULT_MASSES + (20.0, 50.0)
    pole_masses: tuple[float, ...] = (10.0, 20.0, 35.0, 50.0)
    ideal_soft_case: bool = True
    sim_grid_n: int = 100  # grid points per axis of the map of the robot as simulated
    # Findings' robustness (None: every operator variant), seeds and trials per (variant, set);
    # the mechanism's trials per pair; the design check's seeds and trials per candidate.
    robust_variants: int | None = None
    robust_seeds: tuple[int, ...] = (0, 1, 2)
    robust_reps: int = 4
    mechanism_reps: int = 4
    design_seeds: tuple[int, ...] = (0, 1, 2)
    design_reps: int = 4
    fault_scenarios: tuple[str, ...] | None = None  # None: every file of scenarios/faults/
    # The arm's physics: robot, sweeps (None: by mode), tip-stiffness frequencies [Hz],
    # joint-stiffness scales, tool masses added [kg], one assumption changed at a time, the task's
    # poses (None: all of analysis.workspace.task_poses) and the robust set's (m, b) grid.
    physical_robot: str = "iiwa7_physical"
    ideal_robot: str = "iiwa7"  # the paper's assumptions: its T_i imposed on ideal joints
    physics_sweep_config: SweepConfig | None = None
    stiffness_freqs_hz: tuple[float, ...] = STIFFNESS_FREQS_HZ
    sens_scales: tuple[float, ...] = STIFFNESS_SCALES
    sens_tool_extra_kg: tuple[float, ...] = TOOL_EXTRA_KG
    sens_assumptions: bool = True
    workspace_poses: tuple[str, ...] | None = None
    workspace_n_m: int = 24
    workspace_n_b: int = 48

    @classmethod
    def make(cls, quick: bool, seed: int = 0) -> ReproduceConfig:
        """The full report, or the quick one (CI)."""
        if not quick:
            return cls(seed=seed)
        return cls(
            quick=True,
            seed=seed,
            reps=1,
            grid_n=60,
            boundary_masses=(20.0, 50.0),
            pole_masses=(20.0,),
            ideal_soft_case=False,
            sim_grid_n=40,
            robust_variants=3,
            robust_seeds=(0,),
            robust_reps=2,
            mechanism_reps=1,
            design_seeds=(0,),
            design_reps=1,
            fault_scenarios=("release", "sensor_noise"),
            stiffness_freqs_hz=(0.0, 1.0, 5.0, 10.0, 20.0),
            sens_scales=(0.4, 1.0, 3.0),
            sens_tool_extra_kg=(0.0, 2.0),
            sens_assumptions=False,
            workspace_poses=QUICK_TASK_POSES,
            workspace_n_m=8,
            workspace_n_b=16,
        )

    def sweep(self) -> SweepConfig:
        """The default robot's sweeps: quick, 10 frequencies from 0.05 Hz (no multisine)."""
        if self.quick:
            return SweepConfig(fmin=0.05, nfreq=10, multisine_below_hz=0.0)
        return SweepConfig()

    def physics_sweep(self) -> SweepConfig:
        """The physical robot's sweeps (three cases): quick, 5 frequencies from 0.2 Hz."""
        if self.physics_sweep_config is not None:
            return self.physics_sweep_config
        if self.quick:
            return SweepConfig(fmin=0.2, nfreq=5, multisine_below_hz=0.0)
        return SweepConfig()
