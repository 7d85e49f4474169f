"""The population evaluator on the real batch plant + controller law cores."""
import numpy as np

from hcs_ga_tuner.objective import PopulationEvaluator


def test_batch_rows_are_independent_and_deterministic():
    from hcs_plant_sim.scenario import load_scenario
    ev = PopulationEvaluator(load_scenario('paper_case1'), None, duration_s=6.0)
    g = np.array([[0.1, 0.5, 0.0], [0.5, 5.0, 0.05], [0.3, 0.5, 0.0]])
    j = ev(g)
    assert j.shape == (3,) and np.isfinite(j).all()
    np.testing.assert_allclose(ev(g), j)                       # deterministic
    np.testing.assert_allclose(ev(g[1:2]), j[1:2], rtol=1e-9)  # a row does not depend on the others
    np.testing.assert_allclose(ev(g[::-1]), j[::-1], rtol=1e-9)
    assert ev.evaluations == 3 + 3 + 1 + 3
    c = ev.confirm(g)
    assert c.objective.shape == (3,) and len(c.reasons) == 3
    # the step test runs the same scenario with the sea switched off
    assert ev.calm_scenario.sea['height_m'] == 0.0 and ev.scenario.sea['height_m'] > 0.0
    assert np.isfinite(c.objective).all() and not np.allclose(c.objective, j)
