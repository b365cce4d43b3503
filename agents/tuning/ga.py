"""A genetic algorithm (pymoo's ``GA``) whose whole population is scored in one batched rollout.

The paper tunes lam with a GA; this is pymoo's real-coded GA (tournament selection, simulated binary
crossover, polynomial mutation, duplicates eliminated) driven through pymoo's ask-and-tell interface,
so that each generation's population goes to :meth:`vo_gym.agents.tuning.objective.Objective.evaluate` as one
array: one :func:`vo_gym.core.planner.rollout_batch` call per generation, over every scenario. The
search runs in the unit cube of the parameters (log-scale ones logarithmically).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vo_gym.agents.tuning._pymoo import PymooTuner
from vo_gym.agents.tuning.base import Recorder
from vo_gym.agents.tuning.objective import Objective

__all__ = ["GATuner"]


class GATuner(PymooTuner):
    """pymoo's GA over the unit cube of the tuned parameters.

    Args:
        seed: pymoo's seed (the same seed gives the same history).
        pop_size: individuals per generation (default 20).
        progress: show a tqdm bar.

    The default budget is 300 evaluations (15 generations of 20) for lam alone, 100 more per
    extra parameter; the last generation is cut short when the budget ends inside it.
    """

    name = "ga"

    def default_budget(self, n_params: int) -> int:
        return 300 + 100 * (n_params - 1)

    def _run(self, objective: Objective, recorder: Recorder) -> dict[str, Any]:
        from pymoo.algorithms.soo.nonconvex.ga import GA
        from pymoo.core.evaluator import Evaluator
        from pymoo.core.problem import Problem
        from pymoo.problems.static import StaticProblem

        n = objective.dim
        problem = Problem(n_var=n, n_obj=1, xl=np.zeros(n), xu=np.ones(n))
        pop_size = min(self.pop_size, recorder.remaining)
        algorithm = GA(pop_size=max(pop_size, 2), eliminate_duplicates=True)
        algorithm.setup(problem, termination=("n_eval", recorder.budget), seed=self.seed, verbose=False)
        generations = 0
        while algorithm.has_next() and recorder.remaining > 0:
            pop = algorithm.ask()
            U = pop.get("X")
            if len(U) > recorder.remaining:  # the budget ends inside this generation
                recorder.evaluate(objective.from_unit(U[: recorder.remaining]))
                break
            ev = recorder.evaluate(objective.from_unit(U))
            Evaluator().eval(StaticProblem(problem, F=ev.score[:, None]), pop)
            algorithm.tell(infills=pop)
            generations += 1
        return {"generations": generations, "pop_size": pop_size}
