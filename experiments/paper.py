"""The papers' numbers, as their text states them (RA-L seed 001, augmentation seed 000).

Where a table's cells are not in the text, the cell is None and only what the text says is
kept: e.g. RA-L Table I gives 49/50 for ours with the one failure on lock 3, and says both
DMPs fail even on lock 1, the demonstration's own lock.
"""

from __future__ import annotations

#: (method, instance, condition) -> (successes, trials)
RAL_TRANSFER: dict[tuple[str, str, str], tuple[int | None, int | None]] = {
    **{("ours", f"latch_lock_{i}", "demo lock 1"): (9 if i == 3 else 10, 10) for i in range(1, 6)},
    ("dmp", "latch_lock_1", "demo lock 1"): (0, 10),
    ("dmp_force", "latch_lock_1", "demo lock 1"): (0, 10),
}

#: Table II: 43 of 50 up to 40° (the text gives the total); at 60° locks 2 and 5 still open.
RAL_ORIENTATION_TOTALS: dict[str, tuple[int, int]] = {"40deg": (43, 50)}
RAL_ORIENTATION_60_WORKS = ("latch_lock_2", "latch_lock_5")

#: Cabinet: 45/45, 15 trials per compartment over 3 grasp locations.
RAL_CABINET: dict[str, tuple[int, int]] = {
    "cabinet_drawer": (15, 15),
    "cabinet_door": (15, 15),
    "cabinet_handle_drawer": (15, 15),
}

#: Geometric baseline: fails on locks 1 and 4 (trial count not given).
RAL_GEOMETRIC: dict[str, tuple[int, int | None]] = {
    "latch_lock_1": (0, None),
    "latch_lock_4": (0, None),
}

#: Augmentation paper, Table II (opening latch locks after the grasp, 10 trials per lock):
#: ours 100 % on locks 1-3; "w/o augmentation" (the RA-L extraction [2]) 0 %, 30 %, 20 %.
AUG_OPEN: dict[tuple[str, str], tuple[int | None, int | None]] = {
    **{("ours", f"latch_lock_{i}"): (10, 10) for i in range(1, 4)},
    ("ral", "latch_lock_1"): (0, 10),
    ("ral", "latch_lock_2"): (3, 10),
    ("ral", "latch_lock_3"): (2, 10),
}

#: Sec. V-B: 10 trials per drawer, "a 100 % success rate ... on both the original as well as
#: the transferred drawer"; no baseline is given.
AUG_DRAWER: dict[tuple[str, str], tuple[int | None, int | None]] = {
    ("ours", "drawer_handle_1"): (10, 10),
    ("ours", "drawer_handle_2"): (10, 10),
}

#: Sec. V-C: "10/10 times for chain lock 1 and 9/10 times for chain lock 2 and 3"; no
#: baseline is given.
AUG_CHAIN: dict[tuple[str, str], tuple[int | None, int | None]] = {
    ("ours", "chain_lock_1"): (10, 10),
    ("ours", "chain_lock_2"): (9, 10),
    ("ours", "chain_lock_3"): (9, 10),
}

#: Augmentation paper, Table I (grasping a lock moved during the approach, 10 trials per
#: lock): ours 10/10 on locks 1-3; SIFT-based visual servoing 3/10 on lock 1; "w/o
#: augmentation" 0/10 (the text gives lock 1's cells only for the baselines).
AUG_GRASP: dict[tuple[str, str], tuple[int | None, int | None]] = {
    **{("ours", f"latch_lock_{i}"): (10, 10) for i in range(1, 4)},
    ("sift", "latch_lock_1"): (3, 10),
    ("wo_aug", "latch_lock_1"): (0, 10),
}

#: Augmentation paper, Table III (grasp, then open, a lock moved during the approach among
#: distractors, 10 trials per lock): ours 100 %, 100 %, 70 % ("All three failures in lock 3
#: were due to the robot failing to grasp the knob").
AUG_FULL: dict[tuple[str, str], tuple[int | None, int | None]] = {
    ("ours", "latch_lock_1"): (10, 10),
    ("ours", "latch_lock_2"): (10, 10),
    ("ours", "latch_lock_3"): (7, 10),
}

#: Sec. V-B: grasping and opening both drawers, 10 trials each in a dynamic scene, "a 100 %
#: success rate".
AUG_DRAWER_FULL: dict[tuple[str, str], tuple[int | None, int | None]] = {
    ("ours", "drawer_handle_1"): (10, 10),
    ("ours", "drawer_handle_2"): (10, 10),
}
