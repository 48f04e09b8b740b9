"""The `opensim` engine's worker (docs/backends.md): the limb of a trilimb run
in OpenSim 4.6, integrated by its Manager, and OpenSim's StaticOptimization
of a posture. trilimb starts one worker per thread and keeps it for the
command; each request is one JSON line on stdin, each answer one JSON line
on stdout (an answer of the form {"error": "..."} is a refusal of that
request; the worker goes on). Nothing else reaches that stdout: OpenSim's
own console log, several lines for every Manager.integrate and so millions
in a report, is sent nowhere (the cost counts read it from a string sink),
and Python's messages go to stderr.

Requests (`kind`):

  hello       -> {"opensim": version}
  simulate    {model, run}
              -> {"t": [...], "theta": [[...]], "omega": [[...]],
                  "end": {"status": "finished" | "joint_limit" | "settled" |
                          "failed", "t", "joint", "region",
                          "reason": "max_steps" | "non_finite" | "integrator"
                          (with "failed"), "variable" (index into [q, u],
                          with "non_finite"), "problem" (words)},
                  "cost": {"rhs_evals", "steps", "rejected"}, "wall_s"}
  statics     {model, postures: [[theta...]]}
              -> {"activation": [[[aA, aB], ...] or null, ...], "wall_s"}
              (null: OpenSim found no answer at that posture; a limb of
              one pair per joint)
  export      {model, activation: [a per muscle], name}
              -> {"osim": the model file's text}
              (the limb as simulate builds it, its muscles at constant
              activation: `trilimb export --format osim`)
  paths       {model, postures: [[theta...]]}
              -> {"paths": [[{"length", "moment_arms": [...]}, ...], ...]}
              (each spanning muscle's path, a GeometryPath or a
              FunctionBasedPath: its length and OpenSim's moment arm
              -dL/dq at every joint)

model: {"links": [{"mass", "length", "com", "inertia"}], "base_offset", "gravity": [gx, gy],
        "kf", "ktau", "ranges": [[lo, hi] per joint], "muscles": M,
        "joints": [{"joint", "muscles": [iA, iB], "r", "flexor": spec,
                    "extensor": spec}],
        "spanning": [{"muscle", "spec", "scale", "origin": end,
                      "insertion": end, "range": [lo, hi], "first_joint"}
                     or {"muscle", "spec", "scale", "offset",
                      "coefficients": [[joint, c]], "range", "first_joint"}]}
end:   {"link": i (-1: the ground), "point": [p0, p1]} in trilimb's body
       frame (x along the link from its proximal tip; the ground's along
       psi0, down)
spec:  {"voigt": {"fmax", "x0", "xmin", "xmax", "kl", "kpe", "kv"}} or
       {"exponential": {"fmax", "l0", "stiffness", "damping", "lmin", "lmax"}}
run:   {"theta0", "omega0", "duration", "sample_interval",
        "pieces": [{"t0", "t1", "a": [a per muscle]}], "accuracy",
        "integrator", "max_steps", "regions": [{"centre", "metric", "level"}],
        "rest": {"tolerance", "window"} or null}
       With "rest", a run whose last piece holds every joint angle within a
       band `tolerance` (rad) wide over `window` (s) of samples stops there
       (the at-rest hold of trilimb's fixed-step driver, backends/src/record.rs
       `RestWatch`): the answer's "at_rest" is that sample's time, and
       trilimb repeats its state at the remaining samples.

Conventions (docs/model.md sections 2 and 4): OpenSim's coordinate of
joint i is q = theta - pi, so that q = 0 hangs straight; the flexor A's own
length and rate are (theta, omega), the extensor B's (2 pi - theta, -omega);
the torque opening the joint is r (F_B - F_A), one
ExpressionBasedCoordinateForce per joint, rebuilt for each piece of the
activation schedule (its expression holds the piece's activations as
numbers). A muscle between two attachment points (docs/model.md
section 9) is an ExpressionBasedPointToPointForce between them: OpenSim
computes its length d and rate ddot, and its tension F(d/s, ddot/s, a)
pulls the points together. A muscle on constant moment arms, whose own
coordinate is x = offset + sum c_j theta_j (docs/model.md section 9), is an
ExpressionBasedPathForce along a FunctionBasedPath: its length s x, a
polynomial of degree 1 in the coordinates it crosses, and its tension
F(x, xdot, a) from that length and its rate. Link damping kf, ktau is a BushingForce
between the ground and each link's centre of mass with damping only:
force -kf v, torque -ktau psi'.
"""

import json
import math
import os
import signal
import sys
import tempfile
import time

import numpy as np
import opensim as osim

COTH1 = 1.0 / math.tanh(1.0)
PI = repr(math.pi)
# A piece of the schedule is done within END·max(t1, 1) of its end: the
# same tolerance as the Rust drivers' (backends/src/tolerance.rs, `END`),
# held equal by a test in engines/opensim.
END = 1e-12


def num(y):
    """A number as OpenSim's expression grammar reads it: every digit of
    the double (`repr`), no `pi` (the grammar has none)."""
    y = float(y)
    if not math.isfinite(y):
        raise ValueError(f"a parameter is not finite ({y})")
    return repr(y)


def tension(spec, x, v, a):
    """A muscle's tension as an expression in its own length `x` and rate
    `v`, at activation `a`: Voigt's (docs/model.md section 1) or the
    exponential muscle's a Fmax exp(c ((x - l0) + beta v)) (section 9)."""
    if set(spec) == {"exponential"}:
        m = spec["exponential"]
        return (f"{num(a)}*{num(m['fmax'])}*exp({num(m['stiffness'])}*((({x})-{num(m['l0'])})"
                f"+{num(m['damping'])}*({v})))")
    return voigt(spec, x, v, a)


def voigt(spec, x, v, a):
    """The Voigt muscle's tension (docs/model.md section 1) as an expression
    in its own length `x` and rate `v`, at activation `a`:
    Fmax (a fl(x) fv(v) + fpe(x))."""
    if set(spec) != {"voigt"}:
        raise ValueError(f"opensim holds only Voigt and exponential muscles, not {sorted(spec)}")
    m = spec["voigt"]
    fl = f"exp(-(({x})-{num(m['x0'])})^2/{num(m['kl'])})"
    fv = f"{num(COTH1)}*tanh(exp({num(m['kv'])}*({v})))"
    fpe = f"(-{num(m['kpe'])}*(({x})-{num(m['xmin'])})/(({x})-{num(m['xmax'])}))"
    return f"{num(m['fmax'])}*({num(a)}*{fl}*{fv}+{fpe})"


def pair_expression(joint, a_a, a_b):
    """The opening torque r (F_B - F_A) in OpenSim's q = theta - pi, qdot."""
    fa = voigt(joint["flexor"], f"q+{PI}", "qdot", a_a)
    fb = voigt(joint["extensor"], f"{PI}-q", "-qdot", a_b)
    return f"{num(joint['r'])}*(({fb})-({fa}))"


def site(model_req, end):
    """An attachment in its OpenSim body's frame: trilimb's (p0, p1) has p0
    along the link (-y here) and p1 a quarter turn counter-clockwise (+x);
    link 1's proximal tip is com + base_offset above its pivot."""
    p0, p1 = end["point"]
    if end["link"] == 0:
        return osim.Vec3(p1, model_req["links"][0]["com"] + model_req["base_offset"] - p0, 0.0)
    return osim.Vec3(p1, -p0, 0.0)


def body_name(end):
    return "ground" if end["link"] < 0 else f"link{end['link']}"


def body_of(model, end):
    return model.getGround() if end["link"] < 0 else model.getBodySet().get(f"link{end['link']}")


def arms_path(m):
    """A muscle on constant arms' FunctionBasedPath: the length s x =
    s (offset + sum c_j (q_j + pi)) over the coordinates of the joints it
    crosses; OpenSim takes its moment arms -dL/dq and its rate from the
    polynomial's derivatives. MultivariatePolynomialFunction orders a
    degree-1 polynomial's coefficients as the constant, then the last
    coordinate's down to the first's."""
    s, coefficients = m["scale"], m["coefficients"]
    path = osim.FunctionBasedPath()
    for j, _ in coefficients:
        path.appendCoordinatePath(f"/jointset/joint{j}/q{j}")
    terms = [s * (m["offset"] + sum(c * math.pi for _, c in coefficients))]
    terms += [s * c for _, c in reversed(coefficients)]
    values = osim.Vector(len(terms), 0.0)
    for k, v in enumerate(terms):
        values.set(k, v)
    length = osim.MultivariatePolynomialFunction()
    length.setDimension(len(coefficients))
    length.setOrder(1)
    length.setCoefficients(values)
    path.setLengthFunction(length)
    return path


def add_path(act, model, model_req, m, tag):
    """A spanning muscle's path on the PathActuator `act`: the straight
    GeometryPath between its attachments, or its constant arms'
    FunctionBasedPath."""
    if "origin" not in m:
        act.set_path(arms_path(m))
        return
    o, i = m["origin"], m["insertion"]
    act.addNewPathPoint(f"{tag}o", body_of(model, o), site(model_req, o))
    act.addNewPathPoint(f"{tag}i", body_of(model, i), site(model_req, i))


def build(model_req, activation, geometry=False):
    """The limb as an OpenSim model at constant `activation` (one per
    muscle), and its coordinates. Bodies: origin at the proximal pivot,
    centre of mass `com` along the link (-y when q = 0), `inertia` about
    it; link 1's pivot is `base_offset` from its centre (-com at the tip, 0
    at the centre). With `geometry`, each spanning muscle is a
    PathActuator's path instead (no force), for its length and moment
    arms."""
    model = osim.Model()
    gx, gy = model_req["gravity"]
    model.setGravity(osim.Vec3(gx, gy, 0.0))
    ground = model.getGround()
    parent = ground
    coords = []
    links = model_req["links"]
    b = model_req["base_offset"]
    for i, link in enumerate(links):
        m, inertia = link["mass"], link["inertia"]
        com = b if i == 0 else -link["com"]
        body = osim.Body(f"link{i}", m, osim.Vec3(0, com, 0), osim.Inertia(inertia, inertia, inertia))
        model.addBody(body)
        if i == 0:
            pivot = 0.0
        elif i == 1:
            pivot = -((links[0]["length"] - links[0]["com"]) - b)
        else:
            pivot = -links[i - 1]["length"]
        joint = osim.PinJoint(f"joint{i}", parent, osim.Vec3(0, pivot, 0), osim.Vec3(0, 0, 0),
                              body, osim.Vec3(0, 0, 0), osim.Vec3(0, 0, 0))
        model.addJoint(joint)
        coord = joint.updCoordinate()
        coord.setName(f"q{i}")
        # trilimb ends the run at the muscles' range; OpenSim's own range
        # and clamping stay out of the way.
        coord.setRangeMin(-100.0)
        coord.setRangeMax(100.0)
        coord.setDefaultClamped(False)
        coords.append(coord)
        kf, ktau = model_req["kf"], model_req["ktau"]
        if kf > 0 or ktau > 0:
            frame = osim.PhysicalOffsetFrame(f"com{i}", body, osim.Transform(osim.Vec3(0, com, 0)))
            body.addComponent(frame)
            zero = osim.Vec3(0, 0, 0)
            bushing = osim.BushingForce(f"damping{i}", ground, frame, zero, zero,
                                        osim.Vec3(kf, kf, kf), osim.Vec3(ktau, ktau, ktau))
            model.addForce(bushing)
        parent = body
    for joint in model_req["joints"]:
        i = joint["joint"]
        a_a, a_b = (activation[k] for k in joint["muscles"])
        force = osim.ExpressionBasedCoordinateForce(f"q{i}", pair_expression(joint, a_a, a_b))
        force.setName(f"pair{i}")
        model.addForce(force)
    for m in model_req["spanning"]:
        k, s = m["muscle"], m["scale"]
        if geometry:
            act = osim.PathActuator()
            act.setName(f"path{k}")
            add_path(act, model, model_req, m, f"m{k}")
            model.addForce(act)
        elif "origin" in m:
            o, i = m["origin"], m["insertion"]
            expr = tension(m["spec"], f"d/{num(s)}", f"ddot/{num(s)}", activation[k])
            force = osim.ExpressionBasedPointToPointForce(
                body_name(o), site(model_req, o), body_name(i), site(model_req, i), expr)
            force.setName(f"muscle{k}")
            model.addForce(force)
        else:
            # The stretch `s` is the path's whole length (resting length
            # 0, never clamped) and `ldot` its rate.
            expr = tension(m["spec"], f"s/{num(s)}", f"ldot/{num(s)}", activation[k])
            force = osim.ExpressionBasedPathForce(f"muscle{k}", 0.0, expr, False)
            force.set_path(arms_path(m))
            model.addForce(force)
    model.finalizeConnections()
    return model, coords


def spanning_outside(model_req, model, state):
    """The first joint of the first spanning muscle whose own coordinate
    (d/s between two points, or linear in the angles) is not strictly
    inside its range, or None (the state realized to
    positions)."""
    for m in model_req["spanning"]:
        if "origin" in m:
            pts = []
            for end in (m["origin"], m["insertion"]):
                p = body_of(model, end).findStationLocationInGround(state, site(model_req, end))
                pts.append((p.get(0), p.get(1)))
            x = math.hypot(pts[1][0] - pts[0][0], pts[1][1] - pts[0][1]) / m["scale"]
        else:
            coords = model.getCoordinateSet()
            x = m["offset"] + sum(c * (coords.get(f"q{j}").getValue(state) + math.pi)
                                  for j, c in m["coefficients"])
        lo, hi = m["range"]
        if not (lo < x < hi):
            return m["first_joint"]
    return None


INTEGRATORS = {
    "rk-merson": "RungeKuttaMerson",
    "rk-feldberg": "RungeKuttaFeldberg",
    "rk3": "RungeKutta3",
    "cpodes": "CPodes",
    "semi-explicit-euler2": "SemiExplicitEuler2",
    "verlet": "Verlet",
}


LOG = None  # the StringLogSink that main() installs


class Counts:
    """The integrators' work, read off the Manager's log (OpenSim's Python
    API does not expose its integrator): right-hand sides (realizations),
    accepted and attempted steps, summed over the run's Managers."""

    def __init__(self):
        self.done = [0, 0, 0]
        self.current = [0, 0, 0]

    def read(self):
        if LOG is None:
            return
        text = LOG.getString()
        LOG.clear()
        for line in text.splitlines():
            if "number of realizations:" in line:
                self.current[0] = int(line.rsplit(":", 1)[1])
            elif "number of steps taken / attempted:" in line:
                taken, attempted = line.rsplit(":", 1)[1].split("/")
                self.current[1], self.current[2] = int(taken), int(attempted)

    def next_manager(self):
        self.read()
        self.done = [a + b for a, b in zip(self.done, self.current)]
        self.current = [0, 0, 0]

    def total(self):
        self.next_manager()
        rhs, taken, attempted = self.done
        return {"rhs_evals": rhs, "steps": taken, "rejected": attempted - taken}


class Piece:
    """One piece of the schedule: the model at its activations, and a
    Manager that continues from a state."""

    def __init__(self, model_req, run, activation):
        self.model, self.coords = build(model_req, activation)
        self.state = self.model.initSystem()
        self.run = run
        self.model_req = model_req
        self.run_ranges = [tuple(r) for r in model_req["ranges"]]

    def manager(self, t, q, u):
        s = self.state
        s.setTime(t)
        for c, qi, ui in zip(self.coords, q, u):
            c.setValue(s, qi, False)
            c.setSpeedValue(s, ui)
        self.model.realizeVelocity(s)
        mgr = osim.Manager(self.model)
        mgr.setIntegratorMethod(getattr(osim.Manager, "IntegratorMethod_" + INTEGRATORS[self.run["integrator"]]))
        mgr.setIntegratorAccuracy(self.run["accuracy"])
        mgr.setIntegratorInternalStepLimit(int(self.run["max_steps"]))
        mgr.initialize(s)
        return mgr

    def read(self, s):
        return ([c.getValue(s) for c in self.coords], [c.getSpeedValue(s) for c in self.coords])

    def outside(self, s, q):
        """The first joint out of its range at state `s` (angles `q`): a
        joint's own range, then the spanning muscles' length ranges."""
        j = joint_outside(self.run_ranges, q)
        if j is None and self.model_req["spanning"]:
            self.model.realizePosition(s)
            j = spanning_outside(self.model_req, self.model, s)
        return j


def joint_outside(ranges, q):
    """The first joint whose angle theta = q + pi is not strictly inside its
    range, or None."""
    for j, (qi, (lo, hi)) in enumerate(zip(q, ranges)):
        th = qi + math.pi
        if not (lo < th < hi):
            return j
    return None


def region_containing(regions, q, u):
    x = np.array([qi + math.pi for qi in q] + list(u))
    for k, r in enumerate(regions):
        d = x - r["centre"]
        if d @ r["metric"] @ d <= r["level"]:
            return k
    return None


def simulate(req):
    start = time.perf_counter()
    model_req, run = req["model"], req["run"]
    regions = [
        {"centre": np.array(r["centre"]), "metric": np.array(r["metric"]).reshape(len(r["centre"]), -1),
         "level": r["level"]}
        for r in run.get("regions", [])
    ]
    si, end = run["sample_interval"], run["duration"]
    ts, thetas, omegas = [0.0], [list(run["theta0"])], [list(run["omega0"])]
    q = [th - math.pi for th in run["theta0"]]
    u = list(run["omega0"])
    t = 0.0
    counts = Counts()
    k = 1
    outcome = {"status": "finished"}

    def bad_at(piece, t0, q0, u0, t1):
        """What is wrong at t1 reached from (t0, q0, u0): a joint out of
        range, a region entered, an integrator failure, or None; and the
        state there."""
        try:
            mgr = piece.manager(t0, q0, u0)
            s = mgr.integrate(t1)
        except Exception as e:  # OpenSim raises RuntimeError on failure
            text = str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__
            # OpenSim's Manager says so in words when its step limit is
            # reached; that is the one place they are read.
            reason = "max_steps" if "step" in text.lower() and "limit" in text.lower() else "integrator"
            return ("failed", {"reason": reason, "problem": text}), None
        q1, u1 = piece.read(s)
        bad = [i for i, x in enumerate(q1 + u1) if not math.isfinite(x)]
        if bad:
            return ("failed", {"reason": "non_finite", "variable": bad[0], "problem": "the state is not finite"}), None
        j = piece.outside(s, q1)
        if j is not None:
            return ("joint_limit", j), (q1, u1)
        r = region_containing(regions, q1, u1)
        if r is not None:
            return ("settled", r), (q1, u1)
        return None, (q1, u1)

    for p in run["pieces"]:
        if p["t0"] >= end:
            break
        t1 = min(p["t1"], end)
        # Only the last piece can end at rest (every piece is constant).
        rest = RestWatch(run["rest"]) if run.get("rest") and p["t1"] >= end else None
        piece = Piece(model_req, run, p["a"])
        counts.next_manager()
        mgr = piece.manager(t, q, u)
        while t < t1 - END * max(t1, 1.0):
            sample_t = min(k * si, end)
            target = min(sample_t, t1)
            try:
                s = mgr.integrate(target)
                counts.read()
                q1, u1 = piece.read(s)
                problem = None
                if not all(math.isfinite(x) for x in q1 + u1):
                    problem = "failed"
                elif piece.outside(s, q1) is not None or region_containing(regions, q1, u1) is not None:
                    problem = "event"
            except Exception:
                problem = "failed"
            if problem is not None:
                # Locate the event between the last good state (t, q, u)
                # and `target` by bisection, each half integrated by a
                # fresh Manager from the latest good state: a joint limit
                # to 1e-10 s, a capture region (which the other engines
                # check at their step ends) to 1e-6 s.
                lo, hi = t, target
                counts.next_manager()
                what, _ = bad_at(piece, t, q, u, hi)
                good = (q, u)
                width = 1e-6 if what is not None and what[0] == "settled" else 1e-10
                while hi - lo > width * max(1.0, hi):
                    mid = 0.5 * (lo + hi)
                    w, st = bad_at(piece, lo, good[0], good[1], mid)
                    if w is None:
                        lo, good = mid, st
                    else:
                        hi, what = mid, w
                if what is None:
                    what = ("failed", {"reason": "integrator", "problem": "the integrator failed"})
                kind, detail = what
                if kind == "settled":
                    # The run ends on the first state inside the region.
                    _, st = bad_at(piece, lo, good[0], good[1], hi)
                    ts.append(hi)
                    thetas.append([x + math.pi for x in st[0]])
                    omegas.append(list(st[1]))
                    outcome = {"status": "settled", "t": hi, "region": detail}
                else:
                    # The run ends on its last state inside the range.
                    if lo > ts[-1]:
                        ts.append(lo)
                        thetas.append([x + math.pi for x in good[0]])
                        omegas.append(list(good[1]))
                    if kind == "joint_limit":
                        outcome = {"status": "joint_limit", "t": 0.5 * (lo + hi), "joint": detail}
                    else:
                        outcome = {"status": "failed", "t": lo, **detail}
                return answer(ts, thetas, omegas, outcome, counts.total(), start)
            t, q, u = target, q1, u1
            if t == sample_t:
                ts.append(t)
                thetas.append([x + math.pi for x in q])
                omegas.append(list(u))
                k += 1
                if rest is not None and t < end and rest.at_rest(t, thetas[-1]):
                    return answer(ts, thetas, omegas, outcome, counts.total(), start, at_rest=t)
    return answer(ts, thetas, omegas, outcome, counts.total(), start)


def answer(ts, thetas, omegas, outcome, cost, start, at_rest=None):
    return {"t": ts, "theta": thetas, "omega": omegas, "end": outcome, "cost": cost,
            "at_rest": at_rest, "wall_s": time.perf_counter() - start}


class RestWatch:
    """The at-rest hold (the run's "rest"), as trilimb's RestWatch: the
    run is at rest once every joint angle has stayed within a band
    `tolerance` wide since an anchor sample at least `window` earlier; the
    anchor moves to the current sample when a band grows too wide."""

    def __init__(self, rest):
        self.tolerance, self.window = rest["tolerance"], rest["window"]
        self.anchor, self.low, self.high = None, [], []

    def at_rest(self, t, x):
        if self.anchor is not None:
            self.low = [min(lo, v) for lo, v in zip(self.low, x)]
            self.high = [max(hi, v) for hi, v in zip(self.high, x)]
            if all(hi - lo <= self.tolerance for lo, hi in zip(self.low, self.high)):
                return t - self.anchor >= self.window * (1.0 - 1e-9)
        self.anchor, self.low, self.high = t, list(x), list(x)
        return False


def fl(spec, x):
    m = spec["voigt"]
    return math.exp(-((x - m["x0"]) ** 2) / m["kl"])


def statics(req):
    """OpenSim's StaticOptimization at each posture: an AnalyzeTool over a
    constant coordinates file, with the passive forces and gravity in the
    model and an actuator per muscle whose force at control 1 is that
    muscle's active tension at rest there (fv = 1), so that the least sum
    of squared controls is the least-effort answer:

    * a pair's muscles, two CoordinateActuators per joint: the flexor's of
      optimal force r Fmax_A fl_A(theta*) pulling q down (control in
      [-1, 0], its activation minus the control), the extensor's
      r Fmax_B fl_B(2 pi - theta*) pulling it up (control in [0, 1]);
    * a spanning muscle, a PathActuator along its path (between its
      attachments, or its constant arms') of optimal force its active tension
      at its length there, control in [0, 1].

    Ipopt takes at most `max_iterations` per posture.
    The answer per posture is one activation per muscle in the model's
    order, or null where OpenSim finds none."""

    start = time.perf_counter()
    model_req = req["model"]
    out = []
    with tempfile.TemporaryDirectory(prefix="trilimb-opensim-") as tmp:
        for theta in req["postures"]:
            try:
                out.append(static_optimization(model_req, theta, tmp, req["max_iterations"]))
            except Exception:  # OpenSim found no answer at this posture
                out.append(None)
    return {"activation": out, "wall_s": time.perf_counter() - start}


def active_tension(spec, x):
    """A muscle's active tension at rest per unit activation at its own
    length `x` (N): Fmax fl(x) for Voigt (fv(0) = 1), Fmax exp(c (x - l0))
    for the exponential muscle."""
    if set(spec) == {"exponential"}:
        m = spec["exponential"]
        return m["fmax"] * math.exp(m["stiffness"] * (x - m["l0"]))
    return spec["voigt"]["fmax"] * fl(spec, x)


def path_lengths(model_req, theta):
    """Each spanning muscle's path length (m) at `theta`, by OpenSim."""
    model, coords = build(model_req, [0.0] * model_req["muscles"], geometry=True)
    state = model.initSystem()
    for c, th in zip(coords, theta):
        c.setValue(state, th - math.pi, False)
    model.realizePosition(state)
    return [osim.PathActuator.safeDownCast(model.getForceSet().get(f"path{m['muscle']}"))
            .getPath().getLength(state) for m in model_req["spanning"]]


def static_optimization(model_req, theta, tmp, max_iterations):
    """One posture's StaticOptimization (see `statics`): one activation per
    muscle, in the model's order."""
    lengths = path_lengths(model_req, theta) if model_req["spanning"] else []
    model, _ = build(model_req, [0.0] * model_req["muscles"])
    for i, (joint, th) in enumerate(zip(model_req["joints"], theta)):
        r = joint["r"]
        for side, spec, x, lo, hi in (("A", joint["flexor"], th, -1.0, 0.0),
                                      ("B", joint["extensor"], 2 * math.pi - th, 0.0, 1.0)):
            act = osim.CoordinateActuator(f"q{joint['joint']}")
            act.setName(f"{side}{i}")
            act.setOptimalForce(r * spec["voigt"]["fmax"] * fl(spec, x))
            act.setMinControl(lo)
            act.setMaxControl(hi)
            model.addForce(act)
    for m, length in zip(model_req["spanning"], lengths):
        k = m["muscle"]
        act = osim.PathActuator()
        act.setName(f"S{k}")
        add_path(act, model, model_req, m, f"s{k}")
        act.setOptimalForce(active_tension(m["spec"], length / m["scale"]))
        act.setMinControl(0.0)
        act.setMaxControl(1.0)
        model.addForce(act)
    model.finalizeConnections()
    path = os.path.join(tmp, "posture.sto")
    with open(path, "w") as f:
        f.write("posture\nversion=1\nnRows=11\nnColumns=%d\ninDegrees=no\nendheader\n" % (len(theta) + 1))
        f.write("time\t" + "\t".join(f"q{i}" for i in range(len(theta))) + "\n")
        for t in [0.01 * k for k in range(11)]:
            f.write("\t".join(repr(v) for v in [t] + [th - math.pi for th in theta]) + "\n")
    so = osim.StaticOptimization()
    so.setUseModelForceSet(True)
    so.setActivationExponent(2.0)
    so.setConvergenceCriterion(1e-12)
    so.setMaxIterations(int(max_iterations))
    so.setStartTime(0.05)
    so.setEndTime(0.05)
    model.addAnalysis(so)
    tool = osim.AnalyzeTool(model)
    tool.setName("statics")
    tool.setCoordinatesFileName(path)
    tool.setLowpassCutoffFrequency(-1)
    tool.setStatesFromMotion(model.initSystem(), osim.Storage(path), False)
    tool.setInitialTime(0.05)
    tool.setFinalTime(0.05)
    tool.setResultsDir(tmp)
    tool.setPrintResultFiles(False)
    tool.run()
    table = so.getActivationStorage()
    names = table.getColumnLabels()
    cols = [names.get(k) for k in range(names.getSize())]
    last = table.getStateVector(table.getSize() - 1).getData()
    values = {c: last.get(k - 1) for k, c in enumerate(cols) if k > 0}
    act = [None] * model_req["muscles"]
    for i, joint in enumerate(model_req["joints"]):
        a, b = joint["muscles"]
        act[a], act[b] = -values[f"A{i}"], values[f"B{i}"]
    for m in model_req["spanning"]:
        act[m["muscle"]] = values[f"S{m['muscle']}"]
    return act


def paths(req):
    """Each spanning muscle's path at each posture: its length (m)
    and OpenSim's moment arm -dL/dq (m) about every coordinate."""
    model_req = req["model"]
    model, coords = build(model_req, [0.0] * model_req["muscles"], geometry=True)
    state = model.initSystem()
    forces = [osim.PathActuator.safeDownCast(model.getForceSet().get(f"path{m['muscle']}"))
              for m in model_req["spanning"]]
    out = []
    for theta in req["postures"]:
        for c, th in zip(coords, theta):
            c.setValue(state, th - math.pi, False)
        model.realizePosition(state)
        row = []
        for f in forces:
            path = f.getPath()
            row.append({"length": path.getLength(state),
                        "moment_arms": [path.computeMomentArm(state, c) for c in coords]})
        out.append(row)
    return {"paths": out}


def hello(_req):
    return {"opensim": osim.__version__}


def export(req):
    """The limb as an .osim file, built as `simulate` builds a piece of the
    schedule (`build`) at constant activation, named `name`."""
    model, _ = build(req["model"], req["activation"])
    model.setName(req["name"])
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "limb.osim")
        if not model.printToXML(path):
            raise RuntimeError("OpenSim could not write the model")
        with open(path, encoding="utf-8") as f:
            text = f.read()
    # A comment after the XML declaration says what wrote the file (trilimb
    # replaces an existing file only if it carries this mark).
    head, sep, rest = text.partition("\n")
    if not head.startswith("<?xml"):
        head, sep, rest = "", "", text
    note = (f"<!-- trilimb's limb `{req['name']}` as the opensim engine builds it (trilimb export;\n"
            f"     docs/backends.md, \"Exporting the limb\"). -->\n")
    return {"osim": head + sep + note + rest}


HANDLERS = {"hello": hello, "simulate": simulate, "statics": statics, "paths": paths, "export": export}


def watch_trilimb():
    """Forks a watcher that ends this worker once trilimb has exited.

    A request can keep the worker inside OpenSim for minutes, holding
    Python's lock, so the worker itself reads stdin only between requests
    and would outlive a trilimb killed meanwhile, integrating on. The
    watcher checks twice a second whether the worker's parent is still
    the trilimb that started it, and kills the worker once it is not. It
    ends when the worker does (its own parent is then no longer the
    worker). It holds no stdin, stdout or stderr, so trilimb still reads
    the worker's to their end.
    """
    worker, trilimb = os.getpid(), os.getppid()
    if os.fork() != 0:
        return
    quiet = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(quiet, fd)
    while os.getppid() == worker:
        if not parent_is(worker, trilimb):
            os.kill(worker, signal.SIGKILL)
            break
        time.sleep(0.5)
    os._exit(0)


def parent_is(pid, parent):
    """Whether process `pid`'s parent is still `parent`: read from
    /proc/PID/stat where there is one (a process takes a new parent the
    moment its own exits), else whether `parent` still exists."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return int(f.read().rsplit(")", 1)[1].split()[1]) == parent
    except (OSError, ValueError, IndexError):
        pass
    try:
        os.kill(parent, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:  # the number is someone else's process now
        return False


def main():
    global LOG
    watch_trilimb()
    # Answers go to the stdout trilimb reads; whatever else is printed
    # there (OpenSim's console log) goes nowhere.
    protocol = os.fdopen(os.dup(1), "w")
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
    sys.stdout = sys.stderr
    osim.Logger.removeFileSink()
    LOG = osim.StringLogSink()
    osim.Logger.addSink(LOG)
    osim.Logger.setLevelString("info")
    for line in sys.stdin:
        if not line.strip():
            continue
        try:
            req = json.loads(line)
            reply = HANDLERS[req["kind"]](req)
        except Exception as e:  # one line back, whatever went wrong
            reply = {"error": f"{type(e).__name__}: {e}".strip()}
        try:
            # JSON has no NaN: a value that is not finite is an error
            # answer, never a line trilimb cannot read.
            text = json.dumps(reply, allow_nan=False)
        except ValueError as e:
            text = json.dumps({"error": f"the answer held a value that is not finite: {e}"})
        protocol.write(text + "\n")
        protocol.flush()


if __name__ == "__main__":
    main()
