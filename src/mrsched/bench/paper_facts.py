"""The paper's Tables II–IV (one run each, no interval), transcribed from the paper as it prints them, for comparison.

The figures are the paper's (Σ completion, Σ waiting and Σ DAPI in seconds per scheduler × planner), not ours.
"""

PAPER_TABLES: dict[str, dict[str, dict[str, float]]] = {
    "table_II_completion": {
        "min-interference": {"astar": 36931.31, "cbs": 40354.20, "ecbs": 41131.31},
        "rate-monotonic": {"astar": 37329.66, "cbs": 37329.66, "ecbs": 36296.45},
        "darts": {"astar": 36958.35, "cbs": 40518.38, "ecbs": 41387.86},
        "fcfs": {"astar": 36982.85, "cbs": 39487.45, "ecbs": 39504.90},
    },
    "table_III_waiting": {
        "min-interference": {"astar": 14455.12, "cbs": 14008.22, "ecbs": 15062.40},
        "rate-monotonic": {"astar": 16434.75, "cbs": 16014.56, "ecbs": 15193.65},
        "darts": {"astar": 14884.81, "cbs": 16331.97, "ecbs": 15499.36},
        "fcfs": {"astar": 15293.10, "cbs": 15513.45, "ecbs": 15295.41},
    },
    "table_IV_dapi": {
        "min-interference": {"astar": 4502.37, "cbs": 4318.52, "ecbs": 4744.06},
        "rate-monotonic": {"astar": 4990.88, "cbs": 4934.57, "ecbs": 4762.28},
        "darts": {"astar": 4657.79, "cbs": 4869.14, "ecbs": 4813.06},
        "fcfs": {"astar": 4733.10, "cbs": 4715.49, "ecbs": 4761.89},
    },
}


def paper_ratio(scheduler: str, planner: str) -> float:
    """The paper's DAPI / Σ waiting for one cell (its Table IV over its Table III; ``scheduler`` by its paper row
    name, e.g. ``"min-interference"``): ≈ 0.31 in every cell, i.e. the paper's schedulers hardly shift who waits."""
    return PAPER_TABLES["table_IV_dapi"][scheduler][planner] / PAPER_TABLES["table_III_waiting"][scheduler][planner]
