"""Child processes that die with their parent (a leaf: the standard library, and torch inside
:func:`limit_threads`).

Used by the meshcat server (:mod:`autophoto.viz._meshcat_server`) and the study server
(:mod:`autophoto.evaluation.studyweb.server`): servers end with the process that started them;
and by worker processes (the ablation grid, the training benchmark), which also share out the
cores (:func:`limit_threads`).
"""

from __future__ import annotations

import ctypes
import signal
import sys

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def set_death_signal(sig: int = signal.SIGTERM) -> bool:
    """Ask Linux to send ``sig`` to this process when its parent (thread) exits; False where
    unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, ctypes.c_ulong(int(sig)), ctypes.c_ulong(0), ctypes.c_ulong(0),
                          ctypes.c_ulong(0)) == 0
    except (OSError, AttributeError):
        return False


#: the variables that set how many threads torch (OpenMP, MKL) and llvmpipe (MuJoCo's software GL) use
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "LP_NUM_THREADS")


def limit_threads(threads: int) -> None:
    """Make this process use ``threads`` threads for torch and llvmpipe: the environment
    variables for the libraries not yet started, and torch's own setting (torch is imported
    here, so call it before any work)."""
    import os

    for k in THREAD_VARS:
        os.environ[k] = str(int(threads))
    import torch

    torch.set_num_threads(int(threads))


__all__ = ["set_death_signal", "limit_threads", "THREAD_VARS"]
