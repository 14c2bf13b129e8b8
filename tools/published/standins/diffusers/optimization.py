"""The names diffusion_policy's lr_scheduler imports from diffusers.optimization (training only:
no schedule is built on the inference and checkpoint paths)."""
from enum import Enum
from typing import Optional, Union  # noqa: F401  (re-exported, as diffusers does)

from torch.optim import Optimizer  # noqa: F401


class SchedulerType(Enum):
    COSINE = "cosine"


TYPE_TO_SCHEDULER_FUNCTION = {}
