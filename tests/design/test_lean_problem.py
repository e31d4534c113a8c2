"""The paper's tasks run a lighter variant of the penalty kernel (issue 16: a first design
compiles only what it needs): :func:`modarm.design._kernels.lean_problem` marks a problem
with spherical tolerances and the isotropy measure by type, and the kernels then compile no
tolerance-box or sigma-ratio code. The penalty must be the same bits as the general
kernel's."""

import numpy as np

from modarm.design import _kernels as K
from modarm.design.penalty import PenaltyModel, Settings, kernel_problem


def _run(kernel, km, kp, targets, starts, effort, bound):
    Kp, n = targets.shape[0], km.params.shape[0]
    terms, raw, q = np.empty((Kp, K.N_TERMS)), np.empty((Kp, K.N_TERMS)), np.empty((Kp, n))
    total, complete = kernel(km, kp, targets, starts, effort, bound, terms, raw, q)
    return np.float64(total).tobytes(), complete, terms.tobytes(), raw.tobytes(), q.tobytes()


def test_lean_problem_marks_only_spheres_with_isotropy(fig4_task, neighbour_walk):
    model = PenaltyModel(fig4_task)
    a = neighbour_walk(fig4_task, 0, 1)[0]
    chain, anchors = model.compiled(a)
    kp = kernel_problem(anchors, model.problem)
    n = chain.n
    lean = K.lean_problem(kp, n)
    assert isinstance(lean.measure, K.IsotropyMeasure)
    assert isinstance(lean.tol_mode, K.SphereTolerances)
    assert K.lean_problem(lean, n) is lean
    sigma = kp._replace(measure=1)
    assert K.lean_problem(sigma, n) is sigma
    box = kp._replace(tol_mode=np.where(np.arange(kp.tol_mode.size) == 2, 1, 0))
    assert K.lean_problem(box, n) is box
    # the lean kernels compile only the full-pose IK: not for fewer than 6 joints, nor
    # where a point's IK matches fewer rows (a position-only point)
    assert K.lean_problem(kp, 5) is kp
    rows = kp.ik_nrows.copy()
    rows[3] = 3
    position_only = kp._replace(ik_nrows=rows)
    assert K.lean_problem(position_only, n) is position_only


def test_lean_kernel_is_the_general_kernel_bit_for_bit(fig4_task, neighbour_walk):
    model = PenaltyModel(fig4_task)
    st = Settings()
    effort = K.Effort(int(st.starts), float(st.close), int(st.max_iter), float(st.ik_tol),
                      int(st.n_refine), int(st.refine_iter), int(st.refine_ik_iter),
                      float(st.refine_min_step))
    rng = np.random.default_rng(7)
    positive = 0
    for a in neighbour_walk(fig4_task, 5, seed=3):
        chain, anchors = model.compiled(a)
        km = chain.kernel_model()
        kp = kernel_problem(anchors, model.problem)
        starts = rng.random((st.starts + st.extra_starts, chain.n))
        for bound in (np.inf, 0.5):
            got = _run(K.conf_penalty, km, kp, model.problem.targets, starts, effort, bound)
            want = _run(K.conf_penalty_kernel, km, kp, model.problem.targets, starts, effort,
                        bound)
            assert got == want
            positive += np.frombuffer(got[0])[0] > 0.0
    assert positive > 0      # the refinement (argsort, measure, reach terms) ran
