"""Compile the kernels a coupled run needs and exit, so that Taichi's offline cache holds
them for every later process (Taichi writes its cache when a process ends): worker
processes, campaign subprocesses and test subprocesses then start in about a second.

    python -m taichi_wear.warmup [--planets 4]
"""

from __future__ import annotations

import argparse


def warm_up(n_planets: int = 4) -> None:
    import numpy as np

    from .gearset import load_gearset
    from .coupled.loop import WearSettings, run_coupled
    from .stage import Stage

    stage = Stage.build(load_gearset("chen2023", [f"n_planets={n_planets}"] if n_planets != 4 else []))
    # one stage with wear integrals, one without: both kernel variants, and the stiffness kernel
    run_coupled(stage, settings=WearSettings(cycle_limit=1.0, first_settle_periods=1, record_periods=1,
                                          steps_per_period=128, max_stages=1))
    from .dynamics.simulate import DynamicsProblem

    DynamicsProblem(stage).run(1, 1, steps_per_period=128)
    from .layouts import ContactSample, FlankGrid
    from .wear.kernels import integrals_from_history

    hist = ContactSample.pack(roll=[1e-3], half_width=1e-3, peak=1e-3, slide=1e-3)
    grid = FlankGrid.pack(roll0=np.zeros(4), droll=1e-3, inv_droll=1e3)
    integrals_from_history(hist, 0, 0.02, 1.0, 1e-6, grid, 2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planets", type=int, default=4)
    warm_up(ap.parse_args().planets)


if __name__ == "__main__":
    main()
