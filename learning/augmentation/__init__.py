"""Contact augmentation (augmentation paper Sec. III): complete a demonstration's missing
force directions by testing hypotheses on the robot.

One module per job:

- ``changepoints``: change-point segmentation of the demonstrated path (ruptures, PELT);
- ``directions``: m̂ and v₃ of each segment by SVD;
- ``hypotheses``: the force hypotheses of a segment, in the paper's order;
- ``criteria``: judging a test (deviation δ, early events, tolerance ε), pure geometry;
- ``robot``: skills through the daemon's client, watched live; following a path;
- ``executor``: a test on the robot, and bringing the mechanism back (or asking for a reset);
- ``search``: the segment-by-segment search, the policy;
- ``report``: what each test did and took; ``plot``: the paper's Fig. 5.

Nothing here imports the simulator or reads its ground truth: the robot is reached through
the client, and the one thing only the world can do, a reset, is a callable the caller
supplies.
"""

from learning.augmentation.executor import AugmentationConfig, AugmentationError, ResetWorld
from learning.augmentation.search import Augmentation, Progress, augment, plan_augmentation

__all__ = [
    "Augmentation",
    "AugmentationConfig",
    "AugmentationError",
    "Progress",
    "ResetWorld",
    "augment",
    "plan_augmentation",
]
