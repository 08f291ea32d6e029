"""The direct solve of the ball joints along each doll's tree (kinema.physics.jointtree) and the
islands the step runs in parallel (kinema.physics.islands)."""

import numpy as np

from bench.bench_ragdoll import build_kinema
from kinema.physics import World, box, jointtree
from kinema.physics.world import PARALLEL_MIN_BODIES, ThreadChoice


def _doll_world(n=2):
    w = build_kinema(n, 1)
    direct, nodes, tree_start = w._forest()
    return w, direct, nodes, tree_start


def test_forest_covers_every_doll_joint_once_children_before_parents():
    w, direct, nodes, tree_start = _doll_world(3)
    assert direct.all() and len(tree_start) == 4  # one tree per doll, all 30 joints in them
    joints = nodes[nodes[:, 0] == jointtree.JOINT, 1]
    bodies = nodes[nodes[:, 0] == jointtree.BODY, 1]
    assert sorted(joints) == list(range(30)) and sorted(bodies) == list(range(33))
    for k, (kind, idx, parent, side) in enumerate(nodes):
        assert parent == -1 or parent > k  # children first
        if parent >= 0:
            assert nodes[parent, 0] != kind  # bodies and joints alternate
            j = idx if kind == jointtree.JOINT else nodes[parent, 1]
            body = nodes[parent, 1] if kind == jointtree.JOINT else idx
            assert w.joints.bodies[j, side] == body  # ``side`` names the body's end of the joint


def test_loops_and_second_world_anchors_stay_with_gauss_seidel():
    w = World(dt=1 / 240, substeps=1)
    b = [w.add_body(box((0.2, 0.2, 0.2)), (x, 2.0, 0.0)) for x in (0.0, 0.3, 0.6)]
    w.add_ball_joint(b[0], b[1], (0.15, 2.0, 0.0))
    w.add_ball_joint(b[1], b[2], (0.45, 2.0, 0.0))
    w.add_ball_joint(b[2], b[0], (0.3, 2.2, 0.0))  # closes a loop
    w.add_ball_joint(-1, b[0], (-0.1, 2.0, 0.0))
    w.add_ball_joint(-1, b[2], (0.7, 2.0, 0.0))  # a second anchor in the same tree
    w.add_ball_joint(b[0], b[1], (0.15, 2.1, 0.0), compliance=1e-6)  # soft: Gauss-Seidel
    direct, nodes, _ = w._forest()
    assert direct.sum() == 3 and not direct[5]
    assert nodes[-1, 0] == jointtree.JOINT and w.joints.bodies[nodes[-1, 1], 0] == -1  # rooted at the anchor


def test_one_direct_solve_closes_every_joint_to_second_order():
    w, _, nodes, _ = _doll_world(2)
    b = w.bodies
    rng = np.random.default_rng(1)
    tw = np.zeros((len(nodes), jointtree.W_COLS))
    ones = np.ones(len(b))
    for eps in (1e-2, 1e-3):
        x0 = b.x.copy()
        b.x += rng.normal(0.0, eps, b.x.shape)
        g0 = w.joints.gaps(b).max()
        jointtree.factor(b.x, b.q, b.inv_mass, b.inv_inertia, w.joints.params, nodes, 0, len(nodes), tw, ones, False)
        jointtree.solve_positions(b.x, b.q, w.joints.bodies, w.joints.params, nodes, 0, len(nodes), tw)
        g1 = w.joints.gaps(b).max()
        assert g1 < 20 * g0 * g0  # Newton: the gap left is quadratic in the gap before (Gauss-Seidel: linear)
        b.x[:] = x0


def test_velocity_projection_closes_the_joints_and_keeps_momentum():
    w, _, nodes, _ = _doll_world(2)
    b = w.bodies
    rng = np.random.default_rng(2)
    b.v[:] = rng.normal(0.0, 1.0, b.v.shape)
    b.w[:] = rng.normal(0.0, 3.0, b.w.shape)
    m = b.mass
    p0 = (m[:, None] * b.v).sum(0)
    l0 = (np.cross(b.x, m[:, None] * b.v) + b.angular_momentum()).sum(0)
    e0 = b.kinetic_energy().sum()
    tw = np.zeros((len(nodes), jointtree.W_COLS))
    jointtree.factor(b.x, b.q, b.inv_mass, b.inv_inertia, w.joints.params, nodes, 0, len(nodes), tw, np.ones(len(b)), False)
    before = jointtree.solve_velocities(b.x, b.q, b.v, b.w, b.inv_mass, w.joints.bodies, w.joints.params, nodes, 0, len(nodes), tw)
    after = jointtree.solve_velocities(b.x, b.q, b.v, b.w, b.inv_mass, w.joints.bodies, w.joints.params, nodes, 0, len(nodes), tw)
    assert before > 1.0 and after < 1e-12  # every relative anchor velocity is zero after one solve
    # internal constraint impulses: linear and angular momentum unchanged, energy only lost
    assert np.allclose((m[:, None] * b.v).sum(0), p0, atol=1e-9)
    assert np.allclose((np.cross(b.x, m[:, None] * b.v) + b.angular_momentum()).sum(0), l0, atol=1e-9)
    assert b.kinetic_energy().sum() < e0


def test_standard_doll_scene_joint_gap_at_one_substep():
    """The benchmark's scene (dolls dropped on the ground, dt = 1/240 s, one substep): every joint
    within 1 mm during the fall and impacts and at rest (PyBullet's 50 iterations: 0.2-0.3 mm; the
    Gauss-Seidel joints: 2.8-5.5 mm at rest), and no body deeper than 2 cm in the ground at the
    impacts (measured 11 mm; PyBullet in the same scene: 31-35 mm), 1 mm at rest."""
    w = build_kinema(4, 1)
    worst, deepest = 0.0, 0.0
    for _ in range(150):
        w.step(4)
        worst = max(worst, float(w.joints.gaps(w.bodies).max()))
        deepest = min(deepest, float(w.lowest_point().min()))
    assert worst <= 1e-3
    assert w.joints.gaps(w.bodies).max() <= 1e-4  # at rest
    assert deepest > -0.02
    assert w.lowest_point().min() > -1e-3
    # they fell (heads started at 1.9 m) and lie on the ground (mean centre 8-12 cm, as PyBullet's)
    assert w.bodies.x[:, 1].max() < 0.5 and w.bodies.x[:, 1].mean() < 0.15


def test_islands_on_two_threads_match_one_thread_bit_for_bit():
    a = build_kinema(6, 1, threads=1)
    b = build_kinema(6, 1, threads=2)
    a.step(150)
    b.step(150)
    assert np.array_equal(a.bodies.state(), b.bodies.state())


def test_auto_threads_match_one_thread_bit_for_bit():
    """threads=0 from PARALLEL_MIN_BODIES bodies on switches between one and two threads by
    measured speed (ThreadChoice), in pieces: the motion is the same as on one thread."""
    a = build_kinema(24, 1, threads=1)  # 264 bodies
    b = build_kinema(24, 1)
    a.step(80)
    b.step(80)
    assert len(b.bodies) >= PARALLEL_MIN_BODIES
    assert np.array_equal(a.bodies.state(), b.bodies.state())


def test_thread_choice_keeps_the_faster_count_and_rechecks():
    c = ThreadChoice(2)
    seq = []

    def piece(cost):  # cost: seconds per step of each thread count in this piece
        t = c.pick()
        seq.append(t)
        c.record(t, ThreadChoice.PIECE, cost[t] * ThreadChoice.PIECE)

    for _ in range(4):  # alternating start: 2, 1, 2, 1
        piece({1: 0.010, 2: 0.006})
    assert seq == [2, 1, 2, 1] and c.best == 2
    for _ in range(ThreadChoice.RECHECK - 6):
        piece({1: 0.010, 2: 0.006})
    assert set(seq[4:]) == {2}
    piece({1: 0.010, 2: 0.020})  # the second core got busy: the last piece on two threads is slow
    piece({1: 0.010, 2: 0.020})  # the recheck piece runs on one thread and wins
    assert seq[-1] == 1 and c.best == 1
    piece({1: 0.010, 2: 0.020})
    assert seq[-1] == 1
    # within 5 % is no reason to switch
    c2 = ThreadChoice(2)
    for t_cost in (0.010, 0.0102, 0.010, 0.0102):
        t = c2.pick()
        c2.record(t, 1, t_cost)
    assert c2.best == 2


def test_thread_choice_checks_less_often_while_the_choice_holds():
    """Each check the chosen count wins clearly doubles the wait for the next (up to RECHECK_MAX);
    a sudden slowdown of the chosen count brings the check forward to the next piece."""
    c = ThreadChoice(2)
    seq = []

    def piece(cost):
        t = c.pick()
        seq.append(t)
        c.record(t, ThreadChoice.PIECE, cost[t] * ThreadChoice.PIECE)

    quiet = {1: 0.010, 2: 0.006}
    for _ in range(4 + 16 + 32 + 64 + 64 + 64):
        piece(quiet)
    checks = [i + 1 for i, t in enumerate(seq) if t == 1 and i >= 4]  # piece numbers run on one thread
    assert checks == [20, 52, 116, 180, 244]  # waits 16, 32, 64, 64, 64
    piece({1: 0.010, 2: 0.009})  # 1.5x dearer than the piece before: the other core got busy?
    piece({1: 0.010, 2: 0.009})  # checked at once: two threads still win by the margin, and stay
    assert seq[-1] == 1 and c.best == 2 and c.due == c.pieces + ThreadChoice.RECHECK_MAX
    piece({1: 0.010, 2: 0.020})  # now it did
    piece({1: 0.010, 2: 0.020})  # checked at once: one thread wins; checks every RECHECK again
    assert seq[-2:] == [2, 1] and c.best == 1 and c.due == c.pieces + ThreadChoice.RECHECK
