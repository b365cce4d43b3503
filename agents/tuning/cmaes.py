"""CMA-ES (the ``cma`` package, pycma) for tuning several parameters at once: lam, eta, rho0.

The search runs in the unit cube of the parameters (eta on a log scale), from the paper's values
(lam 0.5, eta 1, rho0 2 m) with a step size of 0.25 of the cube, bounds handled by pycma's
``BoundTransform``. Each generation is scored as one batch by the objective: one call of the batched
planner for every candidate on every scenario, each row with its own lam, gains and lookahead (the
planner groups the rows by their gains inside the call, so candidates that never share a field still
cost more than a lam-only generation).

One dimension. pycma does not support 1-D problems (it warns "Optimization in 1-D is not supported
and may bail or work poorly", pycma issues 86 and 302; older versions raised). Its author's advice
(issue 86) is to optimise a 2-D function that ignores the second variable, and that is what this
tuner does for lam alone: it adds a dummy coordinate that the objective never sees. The dummy only
random-walks; the step-size adaptation still acts on lam.

Budget. pycma may stop on its own (flat fitness, tiny step size) before the budget is spent; the
tuner then restarts it, IPOP-style (Auger and Hansen 2005): a doubled population, a fresh seed
derived from ``seed`` and a uniformly random start in the cube (from a generator seeded with
``seed``), until the budget is used. The best evaluation over all restarts is the result.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from vo_gym.agents.tuning.base import Recorder, Tuner
from vo_gym.agents.tuning.objective import Objective
from vo_gym.core.config import check_real
from vo_gym.core.extras import require

__all__ = ["CMATuner"]


class CMATuner(Tuner):
    """CMA-ES via pycma.

    Args:
        seed: pycma's seed (pycma reads 0 as "from the clock", so ``seed + 1`` is passed to it).
            pycma draws from numpy's global generator; its state is restored after the run.
        progress: show a tqdm bar.
        sigma0: initial step size in the unit cube (default 0.25).
        popsize: population size (default pycma's ``4 + 3 ln(n)``).

    The default budget is 150 evaluations for lam alone and 150 per parameter for several.
    """

    name = "cma"

    def __init__(
        self,
        *,
        seed: int | None = 0,
        progress: bool = False,
        sigma0: float = 0.25,
        popsize: int | None = None,
    ) -> None:
        require("cma", "tune", "the cma tuner")
        super().__init__(seed=seed, progress=progress)
        self.sigma0 = check_real("sigma0", sigma0, positive=True)
        self.popsize = (
            None if popsize is None else int(check_real("popsize", popsize, positive=True, integer=True))
        )

    def default_budget(self, n_params: int) -> int:
        return 150 * n_params

    def _run(self, objective: Objective, recorder: Recorder) -> dict[str, Any]:
        cma = require("cma", "tune", "the cma tuner")

        state = np.random.get_state()  # pycma seeds and draws from numpy's global generator
        try:
            return self._search(cma, objective, recorder)
        finally:
            np.random.set_state(state)

    def _search(self, cma, objective: Objective, recorder: Recorder) -> dict[str, Any]:
        n = objective.dim
        dummy = n == 1
        dim = 2 if dummy else n
        x0 = objective.to_unit(np.array([[p.x0 for p in objective.params]]))[0]
        if dummy:
            x0 = np.append(x0, 0.5)
        rng = np.random.default_rng(self.seed)
        popsize = self.popsize
        restarts = 0
        base_seed = 0 if self.seed is None else self.seed
        while recorder.remaining > 0:
            start = x0 if restarts == 0 else rng.uniform(0.0, 1.0, dim)
            opts = {
                "bounds": [[0.0] * dim, [1.0] * dim],
                "seed": (base_seed + 1 + 1000 * restarts) if self.seed is not None else None,
                "verbose": -9,
                "maxfevals": recorder.remaining,
            }
            if popsize is not None:
                opts["popsize"] = popsize
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                es = cma.CMAEvolutionStrategy(start, self.sigma0, opts)
            popsize = es.popsize
            while not es.stop() and recorder.remaining > 0:
                U = np.clip(np.asarray(es.ask(), dtype=np.float64), 0.0, 1.0)
                ev = recorder.evaluate(objective.from_unit(U[:, :n]))
                if len(ev) < len(U):  # the budget ended inside this generation
                    break
                es.tell(list(U), ev.score.tolist())
            restarts += 1
            popsize = 2 * popsize
        return {"restarts": restarts - 1, "dummy_dimension": dummy}
