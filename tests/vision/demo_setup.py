"""The scene and seed of the vision tests' grasp demonstration (``conftest.grasp_demo``)."""

SCENE, SEED = "latch_lock_1", 3
