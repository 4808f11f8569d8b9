"""Equilibrium residual, Jacobians and tangent against central finite differences;
convergence along the sweep; symmetry; failures raise clear errors."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import macpherson as mp
from macpherson.solve.equilibrium import evaluate
from macpherson.solve.newton import NewtonOptions

from ..conftest import URDF_DIR
from ..fd import rel_err, tangent_fd


def _random_state(sm, rng, spread=0.05):
    q = pin.integrate(sm.model, sm.q0, spread * rng.standard_normal(sm.nv))
    lam = 1000.0 * rng.standard_normal(sm.n_constraints)
    return q, lam


def test_tangent_and_jacobian_vs_fd(model, rng):
    sd = model.create_data()
    for _ in range(3):
        q, lam = _random_state(model, rng)
        ev = evaluate(model, sd, q, lam, 0.12)
        k_fd = tangent_fd(
            model.model,
            q,
            lambda x, lam=lam: evaluate(model, sd, x, lam, 0.12, tangent=False).residual,
        )
        p_fd = tangent_fd(
            model.model, q, lambda x, lam=lam: evaluate(model, sd, x, lam, 0.12, tangent=False).phi
        )
        assert rel_err(ev.tangent, k_fd) < 1e-7
        assert rel_err(ev.phi_q, p_fd) < 1e-7
        # R = Phi_q^T lam - Q
        assert np.allclose(ev.residual, ev.phi_q.T @ lam - ev.q_forces, atol=1e-8)


def test_element_forces_vs_energy(model, rng):
    """Q is minus the gradient of the elastic energy (springs and bushings)."""
    from tests.elements.bushing_reference import vee_skew

    sd = model.create_data()

    def energy(q):
        pin.forwardKinematics(model.model, sd.data, q)
        omi = sd.data.oMi
        e = 0.0
        for s in model.springs:
            d = omi[s.b.joint].act(s.b.point) - omi[s.a.joint].act(s.a.point)
            e += 0.5 * s.stiffness * (np.linalg.norm(d) - s.free_length) ** 2
        for b in model.bushings:
            m = (omi[b.a.joint] * b.a.placement).actInv(omi[b.c.joint] * b.c.placement)
            th = vee_skew(m.rotation)
            e += 0.5 * (m.translation @ (b.kt * m.translation) + th @ (b.kr * th))
        return e

    q, lam = _random_state(model, rng)
    ev = evaluate(model, sd, q, lam, 0.1, tangent=False)
    grad = tangent_fd(model.model, q, energy)
    assert rel_err(ev.q_forces, -grad) < 1e-6


def test_sweep_converges_with_small_residual(strut_spec, strut_sweeps):
    """Re-evaluate the equilibrium equations at every configuration a sweep returns."""
    for mode, res in strut_sweeps.items():
        sm = mp.build_model(strut_spec, mode=mode)
        sd = sm.create_data()
        z0 = mp.solve.equilibrium.wheel_centre_height(sm, sd, sm.q0)
        for i, travel in enumerate(res.travel):
            ev = evaluate(sm, sd, res.q[i], res.lam[i], z0 + travel, tangent=False)
            assert np.max(np.abs(ev.residual[sm.active])) < 1e-6  # N, N m
            assert np.max(np.abs(ev.phi)) < 1e-10  # m
        assert np.all(res.iterations <= 6)


def test_tangent_symmetric_at_equilibrium(model):
    sd = model.create_data()
    for travel in (-0.06, 0.0, 0.07):
        eq = mp.solve_equilibrium(model, sd, travel)
        a = model.active
        k = eq.evaluation.tangent[np.ix_(a, a)]
        assert np.max(np.abs(k - k.T)) <= 1e-7 * np.max(np.abs(k))


def test_design_wheel_load_balances_spring(strut_spec):
    """Kinematic mode: virtual work, wheel load x travel rate = spring force x spring rate."""
    sm = mp.build_model(strut_spec, mode="kinematic")
    res = mp.sweep(sm, [-0.001, 0.0, 0.001])
    dl = (res.values["spring_length"][2] - res.values["spring_length"][0]) / 0.002
    load = res.values["wheel_load"][1]
    assert load == pytest.approx(-res.values["spring_force"][1] * dl, rel=1e-5)


def test_out_of_reach_raises(model):
    sd = model.create_data()
    with pytest.raises(
        mp.AssemblyError,
        match=r"travel = \+600\.000 mm; residual = .*"
        r"iterations = \d+",
    ):
        mp.solve_equilibrium(model, sd, 0.6, options=NewtonOptions(max_iter=15))


def test_nan_travel_raises(model):
    with pytest.raises(mp.ConvergenceError, match="travel = nan is not a finite number"):
        mp.solve_equilibrium(model, model.create_data(), float("nan"))
    with pytest.raises(mp.AssemblyError, match="finite values"):
        mp.sweep(model, [0.0, float("nan")])


def test_singular_configuration_raises(strut_spec):
    """Without the kinematic lock the damper rod spins freely: the matrix is singular."""
    import dataclasses

    spec = dataclasses.replace(strut_spec, kinematic_locks=())
    sm = mp.build_model(spec, mode="kinematic")
    with pytest.raises(mp.SingularConfigurationError, match="singular"):
        mp.solve_equilibrium(sm, sm.create_data(), 0.0)


def test_build_model_errors(strut_spec):
    import dataclasses

    with pytest.raises(mp.ModelError, match="mode = 'elastic' is not one of"):
        mp.build_model(strut_spec, mode="elastic")
    bushings = tuple(dataclasses.replace(b, kinematic_joint="none") for b in strut_spec.bushings)
    spec = dataclasses.replace(strut_spec, bushings=bushings)
    with pytest.raises(mp.ModelError, match="joint 'lower_arm_mount' .* would be free"):
        mp.build_model(spec, mode="kinematic")


@pytest.mark.parametrize("grid", ["-80:90:1", "-80:90:17"])
def test_wheel_rate_is_exact_travel_derivative(strut_spec, grid):
    """The sweep's wheel rate equals d(load)/d(travel) from the tangent at each solution, and
    central differences of the wheel load."""
    from macpherson.solve.equilibrium import factorize, wheel_centre_height
    from macpherson.solve.sweep import _derivative

    sm = mp.build_model(strut_spec)
    sd = sm.create_data()
    res = mp.sweep(sm, mp.travel_grid(grid))
    z0 = wheel_centre_height(sm, sd, sm.q0)
    exact = []
    for i, s in enumerate(res.travel):
        ev = evaluate(sm, sd, res.q[i], res.lam[i], z0 + s)
        factorize(sm, sd, ev, travel=s)
        exact.append(-_derivative(sm, sd)[-1])
    # Newton accepts on step size: the factorization is within |d_k| <= 1e-8 m of the solution
    assert np.allclose(res.values["wheel_rate"], exact, rtol=1e-6)
    h = 1e-5
    fd = mp.sweep(sm, [0.03 - h, 0.03 + h]).values["wheel_load"]
    rate = mp.sweep(sm, [0.03]).values["wheel_rate"][0]
    assert rate == pytest.approx((fd[1] - fd[0]) / (2 * h), rel=1e-5)


def test_open_loop_at_design_is_an_error(strut_spec):
    """A closure point 10 cm off would otherwise let Newton assemble another mechanism."""
    import dataclasses

    (h,) = strut_spec.closures
    bad = dataclasses.replace(h, p_bq=(h.p_bq[0], h.p_bq[1] + 0.1, h.p_bq[2]))
    spec = dataclasses.replace(strut_spec, closures=(bad,))
    with pytest.raises(
        mp.AssemblyError,
        match=r"loop closure 'H' is open by 100\.000 mm at the "
        r"design geometry \(its points differ by "
        r"\(0\.000, -100\.000, 0\.000\) mm",
    ):
        mp.build_model(spec)


def test_missing_kinematic_substitute_names_the_link(strut_spec):
    import dataclasses

    bushings = tuple(dataclasses.replace(b, kinematic_joint="none") for b in strut_spec.bushings)
    with pytest.raises(mp.ModelError, match="link 'lower_arm' would be free in kinematic mode"):
        mp.build_model(dataclasses.replace(strut_spec, bushings=bushings), mode="kinematic")


def test_batched_assembly_equals_single(model, rng):
    """The assembly of B configurations at once equals the same assembly one configuration
    at a time (a batch of one, tested against finite differences above), with
    per-configuration bushing rates."""
    from macpherson.solve.assembly import assemble, gather

    sd = model.create_data()
    k = model.kernel
    b = 4
    qs = [
        pin.integrate(model.model, model.q0, 0.05 * rng.standard_normal(model.nv)) for _ in range(b)
    ]
    lams = 1000.0 * rng.standard_normal((b, model.n_constraints))
    z = 0.1 + 0.01 * rng.standard_normal(b)
    rates = None
    if model.bushings:
        kt0 = np.array([x.kt for x in model.bushings])
        kr0 = np.array([x.kr for x in model.bushings])
        rates = (
            kt0 * (1 + 0.1 * rng.standard_normal((b,) + kt0.shape)),
            kr0 * (1 + 0.1 * rng.standard_normal((b,) + kr0.shape)),
        )
    ref = []
    jw, rot, tr = gather(k, model.model, sd.data, np.array(qs))
    for i in range(b):
        ri = None if rates is None else (rates[0][i], rates[1][i])
        ref.append(evaluate(model, sd, qs[i], lams[i], z[i], rates=ri))
    asm = assemble(k, jw, rot, tr, lams, z, rates=rates)
    res, phi, phi_q, tan = asm.residual, asm.phi, asm.phi_q, asm.tangent
    for i in range(b):
        assert rel_err(res[i], ref[i].residual) < 1e-13
        assert rel_err(tan[i], ref[i].tangent) < 1e-13
        assert np.allclose(phi[i], ref[i].phi, atol=1e-15)
        assert np.allclose(phi_q[i], ref[i].phi_q, atol=1e-14)


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_restricted_assembly_is_the_sub_block_of_the_full_one(strut_spec, mode):
    """The Newton's assembly over the active coordinates only (a sensitivity model: 13 of 31)
    equals the active rows and columns of the full assembly, residual, constraint Jacobian
    and tangent; an unknown ``columns`` is refused."""
    from macpherson.description.tolerances import load_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model
    from macpherson.solve.assembly import assemble, gather
    from macpherson.solve.newton import active_kernel, newton

    tol = load_tolerances(URDF_DIR / "macpherson.tolerances.toml", strut_spec)
    sm = build_sensitivity_model(strut_spec, tol, mode=mode)
    sd = sm.create_data()
    rng = np.random.default_rng(3)
    q = np.array([pin.integrate(sm.model, sm.q0, 0.02 * rng.standard_normal(sm.nv))])
    q = np.repeat(q, 3, axis=0)
    lam = 100.0 * rng.standard_normal((3, sm.n_constraints))
    a = sm.active
    assert a.size < sm.nv
    full = assemble(sm.kernel, *gather(sm.kernel, sm.model, sd.data, q), lam, np.zeros(3))
    k = active_kernel(sm)
    part = assemble(k, *gather(k, sm.model, sd.data, q), lam, np.zeros(3))
    assert part.tangent.shape == (3, a.size, a.size)
    assert rel_err(part.residual, full.residual[:, a]) < 1e-14
    assert rel_err(part.phi_q, full.phi_q[:, :, a]) < 1e-14
    assert rel_err(part.tangent, full.tangent[:, a][:, :, a]) < 1e-13
    assert np.array_equal(part.phi, full.phi)
    with pytest.raises(ValueError, match="columns = 'some' must be 'active' or 'all'"):
        newton(sm, sd.data, q, lam, np.zeros(3), np.zeros(3), columns="some")


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_tangent_rows_are_the_rows_of_the_full_tangent(strut_spec, mode):
    """The assembly with the tangent over some rows only (the design sensitivities' active
    rows against every column) gives those rows of the full tangent, real and complex (a
    complex step on the inputs), with the residual, constraint Jacobian and intermediates of
    the full assembly unchanged."""
    from macpherson.description.tolerances import load_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model, design_kernel
    from macpherson.solve.assembly import assemble, gather

    tol = load_tolerances(URDF_DIR / "macpherson.tolerances.toml", strut_spec)
    sm = build_sensitivity_model(strut_spec, tol, mode=mode)
    sd = sm.create_data()
    rng = np.random.default_rng(4)
    q = np.array([pin.integrate(sm.model, sm.q0, 0.02 * rng.standard_normal(sm.nv))])
    q = np.repeat(q, 3, axis=0)
    lam = 100.0 * rng.standard_normal((3, sm.n_constraints))
    a = sm.active
    jw, rot, tr = gather(sm.kernel, sm.model, sd.data, q)
    k = design_kernel(sm)
    for h in (0.0, 1e-20):  # real, then complex inputs
        jwc = jw + 1j * h * rng.standard_normal(jw.shape) if h else jw
        full = assemble(sm.kernel, jwc, rot, tr, lam, np.zeros(3))
        part = assemble(k, jwc, rot, tr, lam, np.zeros(3))
        assert part.tangent.shape == (3, a.size, sm.nv)
        assert rel_err(part.tangent.real, full.tangent[:, a].real) < 1e-14
        if h:
            assert rel_err(part.tangent.imag, full.tangent[:, a].imag) < 1e-13
        assert np.array_equal(part.residual, full.residual)
        assert np.array_equal(part.phi_q, full.phi_q)
        for key, val in full.aux.items():
            assert np.array_equal(part.aux[key], val), key


def test_kept_kinematics_are_a_fresh_gather(strut_spec):
    """A sweep asked to keep its kinematics (``keep_kinematics=True``) leaves the Jacobians
    and placements at its solutions in the workspace, equal to a fresh gather there and
    read-only, with the same results as a sweep without; they are found only for exactly
    those configurations."""
    from macpherson.solve.assembly import gather

    sm = mp.build_model(strut_spec)
    sd = sm.create_data()
    grid = np.linspace(-0.05, 0.05, 13)
    ref = mp.sweep(sm, grid)
    res = mp.sweep(sm, grid, data=sd, keep_kinematics=True)
    assert np.array_equal(res.q, ref.q)
    for key, val in ref.values.items():
        assert np.array_equal(res.values[key], val, equal_nan=True), key
    kept = sd.kinematics_at(res.q)
    fresh = gather(sm.kernel, sm.model, sm.create_data().data, res.q)
    for a, b in zip(kept, fresh, strict=True):
        assert np.array_equal(a, b)
        assert not a.flags.writeable
    assert sd.kinematics_at(res.q[:-1]) is None
    moved = np.array(res.q)
    moved[3, 0] += 1e-12
    assert sd.kinematics_at(moved) is None


def _sweep_pair(model, grid, **kw):
    import sys

    smod = sys.modules["macpherson.solve.sweep"]
    batched = mp.sweep(model, grid, **kw)
    old = smod.BATCH_MIN
    smod.BATCH_MIN = 10**9
    try:
        seq = mp.sweep(model, grid, **kw)
    finally:
        smod.BATCH_MIN = old
    return batched, seq


@pytest.mark.parametrize(
    "mode, perturbed",
    [("compliant", False), ("kinematic", False), ("compliant", True)],
    ids=["compliant", "kinematic", "compliant-perturbed-rates"],
)
def test_batched_sweep_equals_sequential(spec, mode, perturbed):
    """Sweeps of 12 positions or more solve most positions in one batched Newton; the results
    equal the position-by-position continuation to solver precision (also for a perturbed
    design's bushing rates: compliant mode only, kinematic mode has none)."""
    model = mp.build_model(spec, mode=mode)
    kw = {}
    if perturbed:
        assert model.bushings
        kw["rates"] = (
            np.array([b.kt for b in model.bushings]) * 1.1,
            np.array([b.kr for b in model.bushings]) * 0.9,
        )
    batched, seq = _sweep_pair(model, mp.travel_grid("-80:90:5"), **kw)
    for name in ("toe", "camber", "caster", "kpi", "wheel_load"):
        scale = np.max(np.abs(seq.values[name]))
        assert np.max(np.abs(batched.values[name] - seq.values[name])) < 1e-9 * scale, name
    # quantities from the travel derivative: the factorization is within the last step
    for name in ("wheel_rate", "roll_centre_height", "bump_steer"):
        scale = np.max(np.abs(seq.values[name]))
        assert np.max(np.abs(batched.values[name] - seq.values[name])) < 1e-6 * scale, name


_TRAILING_ARM = """<?xml version="1.0"?>
<robot name="trailing_arm" xmlns:sus="urn:rbdo-suspension:urdf:1">
  <link name="chassis"/>
  <link name="arm"/>
  <joint name="arm_pivot" type="revolute">
    <parent link="chassis"/><child link="arm"/><origin xyz="0.6 0.5 0.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="0" velocity="0"/>
  </joint>
  <link name="wheel"/>
  <joint name="hub" type="fixed">
    <parent link="arm"/><child link="wheel"/><origin xyz="0.4 0.25 0.0" rpy="0 0 0"/>
  </joint>
  <sus:coil_spring name="spring" stiffness="30000" free_length="0.35">
    <sus:seat_A link="chassis" xyz="0.85 0.5 0.3"/>
    <sus:seat_B link="arm" xyz="0.25 0.0 0.0"/>
  </sus:coil_spring>
  <sus:wheel link="wheel" spin_axis="0 1 0" tyre_radius="0.3" side="right"/>
  <!-- sus:steer_axis is mandatory: a dummy axis fixed in the arm -->
  <sus:steer_axis>
    <sus:lower link="arm" xyz="0.4 0.2 -0.1"/>
    <sus:upper link="arm" xyz="0.4 0.18 0.2"/>
  </sus:steer_axis>
</robot>
"""


def _trailing_arm_load(s: np.ndarray) -> np.ndarray:
    """Wheel load [N] of the trailing arm at travel ``s`` [m], by virtual work by hand: the
    arm angle ``a`` about +y puts the wheel centre at z = -0.4 sin(a), the spring seat B at
    pivot + 0.25 (cos a, 0, -sin a)."""
    a = np.arcsin(-s / 0.4)
    seat_b = np.stack([0.6 + 0.25 * np.cos(a), 0.5 + 0 * a, -0.25 * np.sin(a)], axis=-1)
    d = seat_b - np.array([0.85, 0.5, 0.3])
    length = np.linalg.norm(d, axis=-1)
    f_b = (30000.0 * (0.35 - length) / length)[:, None] * d  # spring force on seat B
    db = np.stack([-0.25 * np.sin(a), 0 * a, -0.25 * np.cos(a)], axis=-1)
    return -np.sum(f_b * db, axis=-1) / (-0.4 * np.cos(a))


@pytest.mark.parametrize("grid", ["-50:50:10", "-50:50:1"])
def test_one_coordinate_mechanism(tmp_path, grid):
    """A one-DOF suspension (trailing arm on one revolute joint: Pinocchio's Jacobians have a
    single column) sweeps one by one and batched; its wheel load and rate equal the
    virtual-work solution by hand."""
    path = tmp_path / "trailing_arm.urdf"
    path.write_text(_TRAILING_ARM)
    sm = mp.build_model(mp.load_spec(path))
    assert sm.nv == 1
    travel = mp.travel_grid(grid)
    res = mp.sweep(sm, travel)
    assert np.allclose(res.values["wheel_load"], _trailing_arm_load(travel), rtol=1e-9)
    h = 1e-6
    fd = (_trailing_arm_load(travel + h) - _trailing_arm_load(travel - h)) / (2 * h)
    assert np.allclose(res.values["wheel_rate"], fd, rtol=1e-6)
    assert np.all(np.isfinite(res.values["camber"]))


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_design_values_are_the_one_position_characteristics(strut_spec, mode):
    """The design values a sweep reports (computed in the batch of all positions, as its
    row 0) equal the characteristics of the design equilibrium evaluated alone (features
    from a fresh forward kinematics, its own twist); the checks given the design's
    placements equal the ones that compute them."""
    from macpherson.characteristics.features import feature_context, features, geometric_values
    from macpherson.characteristics.screw import knuckle_twist, screw_arrays
    from macpherson.solve.assembly import placements
    from macpherson.solve.equilibrium import kkt_solve, solve_equilibrium
    from macpherson.solve.physical_checks import check_sweep

    sm = mp.build_model(strut_spec, mode=mode)
    sd = sm.create_data()
    grid = np.linspace(-0.06, 0.07, 27)
    res = mp.sweep(sm, grid)
    eq = solve_equilibrium(sm, sd, 0.0)
    e = np.zeros(sm.n_active + sm.n_constraints)
    e[-1] = 1.0
    d = kkt_solve(sd, e)
    x0 = features(sm, sd, eq.q)
    ref = geometric_values(x0, feature_context(sm, sd))
    ref["wheel_load"], ref["wheel_rate"] = eq.wheel_load, -d[-1]
    dv = np.zeros(sm.nv)
    dv[sm.active] = d[: sm.n_active]
    jw = np.reshape(pin.computeJointJacobians(sm.model, sd.data, eq.q), (6, sm.nv))
    ref.update(screw_arrays(sm, x0, knuckle_twist(sm, jw, dv), [-d[-1]], None))
    assert set(res.design) == set(ref)
    for key, val in ref.items():
        v = float(np.ravel(val)[0])
        assert res.design[key] == pytest.approx(v, rel=1e-12, abs=1e-15), key
    kw = dict(design_q=eq.q, design_lam=eq.lam, design_rate=res.design["wheel_rate"])
    args = (sm, res.travel, res.q, res.lam, res.values["wheel_rate"])
    given = check_sweep(
        *args, **kw, design_kinematics=placements(sm.kernel, sm.model, sd.data, eq.q[None])
    )
    assert given == check_sweep(*args, **kw)
