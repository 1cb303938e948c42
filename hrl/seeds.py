"""Which episode seeds are for what: validation (tuning, choosing what ships) and test (the tables only).

Every seed used before `hrl reproduce` existed is validation: the reach figures on reset seeds
1e9 + 0..999 (`hrl eval-option --seed 0`), the pipeline runs on 0.., 10000.., 20000.., 30000.. and the
demonstration and training episodes. Test seeds live from `TEST_BASE` up, are used by `hrl reproduce`
for its tables and for nothing else, and differ per trial, so no two tables share an episode.
"""

from __future__ import annotations

#: Reset seeds at and above this are test seeds (validation seeds are all below 1e9 + 1e6, training and
#: demonstration seeds below 2e9 + 1e7 with the default run seeds).
TEST_BASE: int = 5_000_000_000
#: Test seeds of trial k start at TEST_BASE + k * TRIAL_STRIDE.
TRIAL_STRIDE: int = 1_000_000
#: Offsets inside a trial's block: one per table, so that no two tables share an episode.
TABLE_OFFSETS: dict[str, int] = {"table1_reach": 0, "table2_fixed": 100_000, "learned_nominal": 100_000,
                                 "learned_drop03": 200_000}
#: The validation seeds for choosing what ships (first reset seed of each set, as the commands take them).
VALIDATION: dict[str, int] = {"reach": 0, "pipeline": 20_000, "pipeline_drop": 10_000, "manager_eval": 40_000_000,
                               "lift": 50_000, "reach_select": 70_000}
"""manager_eval: the learned manager's evaluations during its training (`hrl train-manager`: best.pt, the early stop),
far above its training episodes' seeds (seed + copy + num_envs * episode). lift: the Lift family's reach and pipeline
(`hrl eval-option reach --task lift_reach --seed 50000`, `hrl run --task lift --seed 50000`). reach_select: the
episodes a training run chooses its shipped policy among its snapshots on (`TrainConfig.select_from`,
`hrl.train.select`), apart from the reach figures' 0..999 so that those stay a measurement of the choice."""


#: Test seeds of the multi-object tables (issue 17), above every trial's block: the fixed and learned rows of a
#: task share their episodes (a like-for-like row), each task and the clutter measurement have their own.
SORT_BASE: int = TEST_BASE + 50 * TRIAL_STRIDE
SORT_OFFSETS: dict[str, int] = {"sort": 0, "sort_can_bread": 100_000, "sort_cereal_milk": 200_000, "clutter": 300_000}


def sort_seed(table: str) -> int:
    """The first reset seed of a multi-object table (`hrl run --task T --seed`)."""
    return SORT_BASE + SORT_OFFSETS[table]


def table_seed(trial: int, table: str) -> int:
    """The first reset seed of `table` for trial `trial` (`hrl run --seed`; for `hrl eval-option --seed`
    subtract nothing: its reset seeds are EVAL_SEED_OFFSET + seed + e, still in the test range).

    The fixed and learned nominal rows share their episodes on purpose: the same seeds, a like-for-like row.
    """
    if table not in TABLE_OFFSETS:
        raise KeyError(f"unknown table {table!r}; one of {', '.join(TABLE_OFFSETS)}")
    return TEST_BASE + trial * TRIAL_STRIDE + TABLE_OFFSETS[table]


def is_test_seed(seed: int) -> bool:
    return seed >= TEST_BASE


#: Test seeds of the learned manager's per-object rows (issue 22: the strict criterion, 300+ episodes per object with
#: `hrl run --manager learned --object O`), above the multi-object block; one block per object.
PER_OBJECT_BASE: int = TEST_BASE + 60 * TRIAL_STRIDE
PER_OBJECT_OFFSETS: dict[str, int] = {"milk": 0, "bread": 100_000, "cereal": 200_000, "can": 300_000}


def per_object_seed(obj: str) -> int:
    """The first reset seed of the learned manager's row for object `obj`."""
    return PER_OBJECT_BASE + PER_OBJECT_OFFSETS[obj]


#: Test seeds of the scripted place's feasibility check (issue 23: Eq. 21 in at least 99% of 200 episodes per object,
#: `hrl eval-option place --checkpoint scripted --object O --seed S`), one block per object.
SCRIPTED_PLACE_BASE: int = TEST_BASE + 70 * TRIAL_STRIDE


def scripted_place_seed(obj: str) -> int:
    """The `--seed` of the scripted place's feasibility row for object `obj` (eval-option adds its own offset)."""
    return SCRIPTED_PLACE_BASE + PER_OBJECT_OFFSETS[obj]


#: Test seeds of the Lift family (issue 26): the scripted pipeline, the trained reach's Eq. 20 table (`hrl eval-option
#: reach --task lift_reach --seed`) and the fixed pipeline with that reach. Its numbers are those of the scripted place's
#: block, on another scene (robosuite's Lift, not PickPlace), so no episode is shared; a new block starts at 80.
LIFT_BASE: int = TEST_BASE + 70 * TRIAL_STRIDE
LIFT_OFFSETS: dict[str, int] = {"scripted": 0, "reach": 100_000, "fixed": 200_000}


def lift_seed(table: str) -> int:
    """The first reset seed of a Lift table."""
    return LIFT_BASE + LIFT_OFFSETS[table]


#: Test seeds of the recorded-demonstrations measurement (issue 25: 1,000 learned-manager episodes recorded and
#: replayed, `scripts/dataset_1000.py`).
DATASET_BASE: int = TEST_BASE + 80 * TRIAL_STRIDE
