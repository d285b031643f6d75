//! Up to four sweep samples flown together, one per lane of [`F64x4`]: the closed loop's equations
//! ([`adp_law`], the plant of eqs. 1–5, RK4) run once for all lanes; what differs per sample and
//! is cheap (the reference and disturbance lookups, the metrics, the limits) stays per sample, in
//! each sample's own [`Simulation`].
//!
//! A lane computes the bits of its sample's scalar run (tested in `tests/sweep.rs`), so a sweep's
//! rows do not depend on which samples shared a batch. Only the commonest structure flies in
//! lanes: the paper's controller with its critics frozen and no probing, exact sensors, calm air
//! and linear drag, instantaneous motors, the controller evaluated at every RK4 stage, and the
//! same step and horizon in every lane (any parameter may differ: masses, gains, weights,
//! disturbance phases). Any other sample flies alone ([`Simulation::lane_law`] says which).

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{Vector3, Vector4};

use super::Simulation;
use crate::control::adp::{AdpLaw, AdpSignals, adp_law, layout};
use std::sync::Arc;

use crate::control::{Actuation, ControllerState};
use crate::math::Real;
use crate::math::lanes::{F64x4, LANES};
use crate::model::{AttitudeTrig, RigidBodyState, VehicleCoeffs, rigid_body_derivative_trig};
use crate::reference::ReferenceSample;
use crate::telemetry::{ATTITUDE_BASIS_LEN, POSITION_BASIS_LEN};

/// The controller state entries a frozen ADP controller integrates (observers and filters).
const ACTIVE: usize = layout::W_C1;

/// How a sample of a batch ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LaneEnd {
    /// It reached its horizon (its metrics are in its simulation).
    Done,
    /// It stopped on a limit: its simulation's [`Simulation::failure`] says why.
    Failed,
    /// The sweep was stopped.
    Stopped,
}

impl Simulation {
    /// The control law of this simulation when it can fly in a batch's lanes: sweep mode, the
    /// paper's controller frozen (no learning, no probing), exact sensors, no wind force (calm air,
    /// linear drag), instantaneous motors, no zero-order hold, not failed.
    pub fn lane_law(&self) -> Option<&AdpLaw> {
        let simple = self.sweep
            && self.failure.is_none()
            && self.sensors.is_none()
            && self.wind.is_none()
            && self.hold_every.is_none()
            && self.vehicle.motor_bandwidth.is_none();
        let adp = self.controller.as_adp().filter(|a| a.is_frozen())?;
        (simple && self.controller.active_state_len() == ACTIVE).then(|| adp.law())
    }

    /// Whether `other` steps on the same time grid to the same horizon (lanes share one clock).
    fn same_clock(&self, other: &Simulation) -> bool {
        self.dt.to_bits() == other.dt.to_bits()
            && self.t.to_bits() == other.t.to_bits()
            && self.steps == other.steps
            && self.epoch.0.to_bits() == other.epoch.0.to_bits()
            && self.epoch.1 == other.epoch.1
            && self.record_every == other.record_every
            && self.scenario.run.duration.to_bits() == other.scenario.run.duration.to_bits()
    }
}

/// Lane `i` of a vector of lanes.
#[inline(always)]
fn lane3(v: &Vector3<F64x4>, i: usize) -> Vector3<f64> {
    Vector3::new(v[0].0[i], v[1].0[i], v[2].0[i])
}

#[inline(always)]
fn gather3(v: [&Vector3<f64>; LANES]) -> Vector3<F64x4> {
    Vector3::from_fn(|k, _| F64x4::from_fn(|i| v[i][k]))
}

#[inline(always)]
fn gather(v: [f64; LANES]) -> F64x4 {
    F64x4(v)
}

fn gather_body(b: [&RigidBodyState; LANES]) -> RigidBodyState<F64x4> {
    RigidBodyState {
        position: gather3(b.map(|b| &b.position)),
        velocity: gather3(b.map(|b| &b.velocity)),
        attitude: gather3(b.map(|b| &b.attitude)),
        body_rates: gather3(b.map(|b| &b.body_rates)),
    }
}

fn lane_body(b: &RigidBodyState<F64x4>, i: usize) -> RigidBodyState {
    RigidBodyState {
        position: lane3(&b.position, i),
        velocity: lane3(&b.velocity, i),
        attitude: lane3(&b.attitude, i),
        body_rates: lane3(&b.body_rates, i),
    }
}

/// The exogenous signals of one instant, per lane.
struct Exogenous {
    reference: ReferenceSample<F64x4>,
    d_p: Vector3<F64x4>,
    d_a: Vector3<F64x4>,
}

/// What one evaluation of the closed loop gives in every lane.
struct Evaluation {
    body_dot: RigidBodyState<F64x4>,
    state_dot: [F64x4; ACTIVE],
    pwm_cmd: Vector4<F64x4>,
    actuation: Actuation<F64x4>,
    signals: AdpSignals<F64x4>,
    trig: AttitudeTrig<F64x4>,
}

/// Up to [`LANES`] simulations flown together.
struct Lanes<'a> {
    sims: &'a mut [Simulation],
    /// Which lanes still fly (a failed sample's lane keeps computing, on a copy of a live lane).
    live: [bool; LANES],
    /// Simulation of each lane (lanes past the batch's size repeat the first).
    of_lane: [usize; LANES],
    law: AdpLaw<F64x4>,
    plant: VehicleCoeffs<F64x4>,
    body: RigidBodyState<F64x4>,
    /// The controller state's integrated entries (observers and filters).
    ctrl: [F64x4; ACTIVE],
    /// The frozen critics' weights.
    w_c1: [F64x4; POSITION_BASIS_LEN],
    w_c2: [F64x4; ATTITUDE_BASIS_LEN],
    /// Whether every lane looks its reference and disturbance up in one shared table.
    shared_table: bool,
}

impl Lanes<'_> {
    /// The exogenous signals at `t`, from each live lane's own simulation (its memo or table);
    /// a lane that is not live repeats a live one's.
    fn exogenous(&mut self, t: f64) -> Exogenous {
        let fallback = self.live.iter().position(|l| *l).unwrap_or(0);
        if self.shared_table {
            // The same table gives every lane the same values: one lookup.
            let (r, d_p, d_a) = self.sims[self.of_lane[fallback]].exogenous(t);
            let s = F64x4::splat;
            let s3 = |v: Vector3<f64>| v.map(s);
            return Exogenous {
                reference: ReferenceSample {
                    position: s3(r.position),
                    velocity: s3(r.velocity),
                    acceleration: s3(r.acceleration),
                    yaw: s(r.yaw),
                    yaw_rate: s(r.yaw_rate),
                    yaw_accel: s(r.yaw_accel),
                },
                d_p: s3(d_p),
                d_a: s3(d_a),
            };
        }
        let mut r = [ReferenceSample::default(); LANES];
        let mut d_p = [Vector3::zeros(); LANES];
        let mut d_a = [Vector3::zeros(); LANES];
        for lane in 0..LANES {
            let from = if self.live[lane] { lane } else { fallback };
            let sim = &mut self.sims[self.of_lane[from]];
            (r[lane], d_p[lane], d_a[lane]) = sim.exogenous(t);
        }
        Exogenous {
            reference: ReferenceSample {
                position: gather3(std::array::from_fn(|i| &r[i].position)),
                velocity: gather3(std::array::from_fn(|i| &r[i].velocity)),
                acceleration: gather3(std::array::from_fn(|i| &r[i].acceleration)),
                yaw: gather(r.map(|r| r.yaw)),
                yaw_rate: gather(r.map(|r| r.yaw_rate)),
                yaw_accel: gather(r.map(|r| r.yaw_accel)),
            },
            d_p: gather3(std::array::from_fn(|i| &d_p[i])),
            d_a: gather3(std::array::from_fn(|i| &d_a[i])),
        }
    }

    /// The closed loop's derivative at one instant in every lane: the same functions as
    /// [`Simulation::evaluate_at`] with the paper's controller, in lanes.
    #[inline(always)]
    fn evaluate(
        &self,
        body: &RigidBodyState<F64x4>,
        ctrl: &[F64x4; ACTIVE],
        ex: &Exogenous,
    ) -> Evaluation {
        let trig = AttitudeTrig::new(&body.attitude);
        let zero = <F64x4 as num_traits::Zero>::zero();
        let mut state_dot = [zero; ACTIVE];
        let (pwm_cmd, actuation, signals) = adp_law(
            &self.law,
            body,
            &trig,
            &ex.reference,
            ctrl,
            (&self.w_c1, &self.w_c2),
            &[zero; 6],
            (&self.plant, None),
            &mut state_dot,
        );
        let body_dot = rigid_body_derivative_trig(
            &self.plant,
            body,
            &trig,
            &actuation.wrench,
            &ex.d_p,
            &ex.d_a,
        );
        Evaluation {
            body_dot,
            state_dot,
            pwm_cmd,
            actuation,
            signals,
            trig,
        }
    }

    /// Stage 1's per-sample work, as [`Simulation::step`] does it: the controller's output and
    /// telemetry into each live simulation, its sample, its metrics.
    fn publish(&mut self, e: &Evaluation, ex: &Exogenous, t: f64, record: bool) {
        for lane in (0..LANES).filter(|l| self.live[*l]) {
            let sim = &mut self.sims[self.of_lane[lane]];
            let x = sim.plant;
            if record {
                // The HJB residuals and switches the metrics read on recorded steps come from
                // the scalar law (the lanes compute the feedback only): the same output besides.
                let xc = sim.ctrl;
                sim.evaluate_at(t, &x, &xc, None, true, true);
            } else {
                let o = &mut sim.out;
                o.pwm_cmd = Vector4::from_fn(|k, _| e.pwm_cmd[k].0[lane]);
                o.actuation.pwm = Vector4::from_fn(|k, _| e.actuation.pwm[k].0[lane]);
                o.actuation.saturated = e.actuation.saturated.map(|m| m.0[lane]);
                o.actuation.wrench.thrust = e.actuation.wrench.thrust.0[lane];
                o.actuation.wrench.torque = lane3(&e.actuation.wrench.torque, lane);
                let s = &e.signals;
                let tel = &mut o.telemetry;
                tel.d_p_hat = lane3(&s.estimates.force, lane);
                tel.d_a_hat = lane3(&s.estimates.torque, lane);
                tel.attitude_ref = lane3(&s.attitude_ref, lane);
                tel.body_rates_ref = lane3(&s.body_rates_ref.0, lane);
                tel.e1 = s.e1.map(|v| v.0[lane]);
                tel.e2 = s.e2.map(|v| v.0[lane]);
                let w = sim.ctrl.as_slice();
                tel.w_c1.copy_from_slice(&w[layout::W_C1..layout::W_C2]);
                tel.w_c2.copy_from_slice(&w[layout::W_C2..layout::END]);
                tel.hjb_residual = [0.0; 2];
                tel.pi_flag = [false; 2];
                tel.probing = false;
                sim.last_trig = AttitudeTrig {
                    sf: e.trig.sf.0[lane],
                    cf: e.trig.cf.0[lane],
                    st: e.trig.st.0[lane],
                    ct: e.trig.ct.0[lane],
                    sp: e.trig.sp.0[lane],
                    cp: e.trig.cp.0[lane],
                };
            }
            let d_p = lane3(&ex.d_p, lane);
            let d_a = lane3(&ex.d_a, lane);
            let r = ReferenceSample {
                position: lane3(&ex.reference.position, lane),
                velocity: lane3(&ex.reference.velocity, lane),
                acceleration: lane3(&ex.reference.acceleration, lane),
                yaw: ex.reference.yaw.0[lane],
                yaw_rate: ex.reference.yaw_rate.0[lane],
                yaw_accel: ex.reference.yaw_accel.0[lane],
            };
            let trig = sim.last_trig;
            sim.write_latest(&x, &d_p, &d_a, &r, &trig, true);
            sim.metrics.add(&sim.latest, record);
        }
    }

    /// One RK4 step of every lane, as [`Simulation::step`] takes it.
    #[inline(always)]
    fn step(&mut self) {
        let lead = &self.sims[self.of_lane[self.live.iter().position(|l| *l).unwrap_or(0)]];
        let h = lead.dt;
        let t = lead.t;
        let record = lead.steps.is_multiple_of(lead.record_every);
        let t_next = lead.epoch.0 + (lead.steps + 1 - lead.epoch.1) as f64 * h;
        let x = self.body;
        let xc = self.ctrl;

        let ex1 = self.exogenous(t);
        let k1 = self.evaluate(&x, &xc, &ex1);
        self.publish(&k1, &ex1, t, record);

        let half = F64x4::splat(0.5 * h);
        let ex2 = self.exogenous(t + 0.5 * h);
        let k2 = self.evaluate(
            &x.add_scaled(half, &k1.body_dot),
            &stage(&xc, &k1.state_dot, half),
            &ex2,
        );
        let k3 = self.evaluate(
            &x.add_scaled(half, &k2.body_dot),
            &stage(&xc, &k2.state_dot, half),
            &ex2,
        );
        let ex4 = self.exogenous(t_next);
        let full = F64x4::splat(h);
        let k4 = self.evaluate(
            &x.add_scaled(full, &k3.body_dot),
            &stage(&xc, &k3.state_dot, full),
            &ex4,
        );

        let sixth = h / 6.0;
        let mut next = x.add_scaled(F64x4::splat(sixth), &k1.body_dot);
        next = next.add_scaled(F64x4::splat(2.0 * sixth), &k2.body_dot);
        next = next.add_scaled(F64x4::splat(2.0 * sixth), &k3.body_dot);
        next = next.add_scaled(F64x4::splat(sixth), &k4.body_dot);
        self.body = next;
        let (two, sixth) = (F64x4::splat(2.0), F64x4::splat(sixth));
        for i in 0..ACTIVE {
            self.ctrl[i] +=
                (k1.state_dot[i] + (k2.state_dot[i] + k3.state_dot[i]) * two + k4.state_dot[i])
                    * sixth;
        }
    }

    /// Writes every live lane's state back into its simulation, advances its clock and checks its
    /// limits; a lane that breaks one stops flying (its lane then repeats a live lane).
    fn settle(&mut self) {
        for lane in 0..LANES {
            if !self.live[lane] {
                continue;
            }
            let sim = &mut self.sims[self.of_lane[lane]];
            sim.plant.body = lane_body(&self.body, lane);
            let c = sim.ctrl.as_mut_slice();
            for (k, v) in c[..ACTIVE].iter_mut().enumerate() {
                *v = self.ctrl[k].0[lane];
            }
            sim.t = sim.epoch.0 + (sim.steps + 1 - sim.epoch.1) as f64 * sim.dt;
            sim.steps += 1;
            if let Err(e) = sim.check_limits() {
                sim.failure = Some(e);
                self.live[lane] = false;
            }
        }
        // A lane that stopped flying takes a live lane's values, so that it computes nothing
        // extreme beside them; lanes past the batch repeat their first simulation anyway.
        if let Some(src) = self.live.iter().position(|l| *l) {
            for lane in (0..LANES).filter(|l| !self.live[*l]) {
                let body = lane_body(&self.body, src);
                for (v, s) in [
                    (&mut self.body.position, body.position),
                    (&mut self.body.velocity, body.velocity),
                    (&mut self.body.attitude, body.attitude),
                    (&mut self.body.body_rates, body.body_rates),
                ] {
                    for k in 0..3 {
                        v[k].0[lane] = s[k];
                    }
                }
                for c in self.ctrl.iter_mut() {
                    c.0[lane] = c.0[src];
                }
            }
        }
    }
}

/// An RK4 stage of the controller state: `x + scale k`.
#[inline(always)]
fn stage(x: &[F64x4; ACTIVE], k: &[F64x4; ACTIVE], scale: F64x4) -> [F64x4; ACTIVE] {
    let mut s = *x;
    for i in 0..ACTIVE {
        s[i] = x[i] + k[i] * scale;
    }
    s
}

/// The AVX2 build of the lanes' step, where the processor has it (`F64x4` operations become
/// single instructions; the bits are the same: AVX2 has no other rounding).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn step_avx2(lanes: &mut Lanes<'_>) {
    lanes.step();
}

fn step_any(lanes: &mut Lanes<'_>, avx2: bool) {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: `avx2` is true only where the processor reports AVX2 (`fly`).
        unsafe { step_avx2(lanes) };
        return;
    }
    let _ = avx2;
    lanes.step();
}

/// Flies `sims` (at most [`LANES`], each [`Simulation::lane_law`], on the same clock) together to
/// their horizon, checking `stop` every simulated second. Returns how each ended, or `None` when
/// they cannot share lanes (then nothing was flown).
pub fn fly(sims: &mut [Simulation], stop: &AtomicBool) -> Option<Vec<LaneEnd>> {
    let n = sims.len();
    if n == 0 || n > LANES {
        return None;
    }
    if !sims
        .iter()
        .all(|s| s.lane_law().is_some() && s.same_clock(&sims[0]))
    {
        return None;
    }
    let of_lane: [usize; LANES] = std::array::from_fn(|i| if i < n { i } else { 0 });
    let laws: [&AdpLaw; LANES] = of_lane.map(|i| sims[i].lane_law().expect("checked above"));
    let law = AdpLaw::lanes(laws)?;
    let plant = VehicleCoeffs::lanes(of_lane.map(|i| &sims[i].vehicle));
    let body = gather_body(of_lane.map(|i| &sims[i].plant.body));
    let ctrl_of = |i: usize| -> &ControllerState { &sims[i].ctrl };
    let entry = |k: usize| F64x4::from_fn(|lane| ctrl_of(of_lane[lane])[k]);
    let ctrl: [F64x4; ACTIVE] = std::array::from_fn(entry);
    let w_c1 = std::array::from_fn(|k| entry(layout::W_C1 + k));
    let w_c2 = std::array::from_fn(|k| entry(layout::W_C2 + k));
    let shared_table = match &sims[0].table {
        Some(first) => sims
            .iter()
            .all(|s| s.table.as_ref().is_some_and(|t| Arc::ptr_eq(t, first))),
        None => false,
    };
    let per_second = (1.0 / sims[0].dt).ceil().max(1.0) as u64;
    let mut live = [false; LANES];
    live[..n].iter_mut().for_each(|l| *l = true);
    let mut lanes = Lanes {
        sims,
        live,
        of_lane,
        law,
        plant,
        body,
        ctrl,
        w_c1,
        w_c2,
        shared_table,
    };
    #[cfg(target_arch = "x86_64")]
    let avx2 = std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    let avx2 = false;
    let mut steps = 0u64;
    let mut stopped = false;
    // The first live lane's clock is every live lane's.
    let flying = |lanes: &Lanes<'_>| {
        (0..LANES)
            .find(|l| lanes.live[*l])
            .is_some_and(|l| !lanes.sims[lanes.of_lane[l]].finished())
    };
    while flying(&lanes) {
        step_any(&mut lanes, avx2);
        lanes.settle();
        steps += 1;
        if steps.is_multiple_of(per_second) && stop.load(Ordering::Relaxed) && flying(&lanes) {
            stopped = true;
            break;
        }
    }
    let ends = (0..n)
        .map(|i| {
            if lanes.sims[i].failure.is_some() {
                LaneEnd::Failed
            } else if stopped {
                LaneEnd::Stopped
            } else {
                LaneEnd::Done
            }
        })
        .collect();
    Some(ends)
}
