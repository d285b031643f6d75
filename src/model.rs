//! The quadrotor model of the paper, eqs. 1–13: Euler-angle kinematics, Newton–Euler dynamics with drag
//! and compound disturbances, and the rotor/PWM mixer.
//!
//! Frames: the inertial frame `I` has z up (gravity is `-z`); the body frame `B` has its z axis along
//! the thrust. Rotor layout (eq. 11, seen from above):
//!
//! ```text
//!                +x_B
//!             (3) CW
//!               |
//!  +y_B (2) CCW-+- (4) CCW
//!               |
//!             (1) CW
//! ```
//! With z up and tau = r x F, eq. 11's signs put rotor 1 on -x_B, 3 on +x_B, 2 on +y_B, 4 on -y_B.
//! tau_x = K_t l (u2 - u4), tau_y = K_t l (u1 - u3), tau_z = K_o (u1 - u2 + u3 - u4).

use crate::math::Real;
use crate::math::lanes::{F64x4, LANES};
use crate::settings::{Describe, Range, Setting, Visitor};
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// The rigid-body state of the vehicle (`T`: `f64`, or one sample per lane in a sweep's batch).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RigidBodyState<T: Real = f64> {
    /// Position P in the inertial frame, m.
    pub position: Vector3<T>,
    /// Velocity v in the inertial frame, m/s.
    pub velocity: Vector3<T>,
    /// Euler angles Theta = [phi, theta, psi] (roll, pitch, yaw), rad.
    pub attitude: Vector3<T>,
    /// Body rates omega = [p, q, r] in the body frame, rad/s.
    pub body_rates: Vector3<T>,
}

impl<T: Real> RigidBodyState<T> {
    /// `self + k d`, field by field (an RK4 stage).
    #[inline(always)]
    pub fn add_scaled(&self, k: T, d: &Self) -> Self {
        Self {
            position: self.position + d.position * k,
            velocity: self.velocity + d.velocity * k,
            attitude: self.attitude + d.attitude * k,
            body_rates: self.body_rates + d.body_rates * k,
        }
    }
}

/// Physical parameters of the vehicle (Table 1 of the paper by default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vehicle {
    /// Mass m, kg.
    pub mass: f64,
    /// Gravity acceleration g_I, m/s².
    pub gravity: f64,
    /// Distance l from each rotor to the centre, m.
    pub arm_length: f64,
    /// Lift coefficient K_t: thrust of one rotor at full PWM, N.
    pub k_t: f64,
    /// Reaction-torque coefficient K_o: yaw torque of one rotor at full PWM, N·m.
    pub k_o: f64,
    /// Diagonal of the inertia matrix I = diag(Ixx, Iyy, Izz), kg·m².
    pub inertia: [f64; 3],
    /// Diagonal of the translational drag matrix k = diag(kx, ky, kz), N·s/m.
    pub drag: [f64; 3],
    /// Motor bandwidth B_w of eq. 9, rad/s. `None` uses the instantaneous motor model of eq. 10.
    pub motor_bandwidth: Option<f64>,
    /// Drag area C_D A of an optional quadratic drag `-½ rho C_D A |v_air| v_air`, m² (not in the
    /// paper; `None`: the paper's linear drag alone).
    pub drag_area: Option<f64>,
}

/// Air density at sea level (ISA), kg/m³, for the quadratic drag.
pub const AIR_DENSITY: f64 = 1.225;

impl Default for Vehicle {
    fn default() -> Self {
        Self {
            mass: 1.79,
            gravity: 9.81,
            arm_length: 0.20,
            k_t: 12.0,
            k_o: 0.40,
            inertia: [0.03, 0.03, 0.04],
            drag: [0.012, 0.012, 0.012],
            motor_bandwidth: None,
            drag_area: None,
        }
    }
}

impl Describe for Vehicle {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const MASS: Setting = Setting::new("mass", "mass m", "vehicle mass (Table 1: 1.79)")
            .unit("kg")
            .range(Range::positive(1e3));
        const GRAVITY: Setting = Setting::new("gravity", "gravity g", "gravitational acceleration")
            .unit("m/s²")
            .range(Range::closed(0.0, 100.0));
        const ARM_LENGTH: Setting =
            Setting::new("arm_length", "arm length l", "rotor to centre distance")
                .unit("m")
                .range(Range::positive(10.0));
        const K_T: Setting = Setting::new("k_t", "lift K_t", "thrust of one rotor at full PWM")
            .unit("N")
            .range(Range::positive(1e4));
        const K_O: Setting =
            Setting::new("k_o", "reaction K_o", "yaw torque of one rotor at full PWM")
                .unit("N·m")
                .range(Range::positive(1e3));
        const INERTIA: Setting =
            Setting::new("inertia", "inertia I", "diagonal of the inertia matrix")
                .unit("kg·m²")
                .range(Range::positive(1e3));
        const DRAG: Setting = Setting::new("drag", "drag k", "diagonal of the translational drag")
            .unit("N·s/m")
            .range(Range::closed(0.0, 1e3));
        const MOTOR_BANDWIDTH: Setting = Setting::new(
            "motor_bandwidth",
            "motor bandwidth",
            "B_w of the motor lag (eq. 9); absent: instantaneous motors (eq. 10)",
        )
        .unit("rad/s")
        .range(Range::positive(1e4));
        v.number(&MASS, &mut self.mass);
        v.number(&GRAVITY, &mut self.gravity);
        v.number(&ARM_LENGTH, &mut self.arm_length);
        v.number(&K_T, &mut self.k_t);
        v.number(&K_O, &mut self.k_o);
        v.numbers(&INERTIA, &mut self.inertia);
        v.numbers(&DRAG, &mut self.drag);
        v.optional_number(&MOTOR_BANDWIDTH, &mut self.motor_bandwidth, 50.0);
        const DRAG_AREA: Setting = Setting::new(
            "drag_area",
            "drag area C_D A",
            "quadratic drag -½ rho C_D A |v_air| v_air (rho = 1.225 kg/m³; not in the paper); absent: linear drag only",
        )
        .unit("m²")
        .range(Range::closed(0.0, 100.0));
        v.optional_number(&DRAG_AREA, &mut self.drag_area, 0.05);
    }
}

/// Total thrust and body torque produced by the rotors.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Wrench<T: Real = f64> {
    /// Total lift T along the body z axis, N.
    pub thrust: T,
    /// Body torque tau = [tau_x, tau_y, tau_z], N·m.
    pub torque: Vector3<T>,
}

/// The vehicle parameters the equations read, as numbers of type `T`: a [`Vehicle`] for one run,
/// [`VehicleCoeffs`] with one vehicle per lane for a sweep's batch (its samples' masses differ).
pub trait MassProperties<T: Real> {
    /// m, kg.
    fn mass(&self) -> T;
    /// g_I, m/s².
    fn gravity(&self) -> T;
    /// l, m.
    fn arm_length(&self) -> T;
    /// K_t, N.
    fn k_t(&self) -> T;
    /// K_o, N·m.
    fn k_o(&self) -> T;
    /// diag(I), kg·m².
    fn inertia(&self) -> [T; 3];
    /// diag(k), N·s/m.
    fn drag(&self) -> [T; 3];
}

/// The accessors of [`MassProperties`] for a struct whose fields carry the same names.
macro_rules! mass_properties_of_fields {
    ($t:ty) => {
        #[inline(always)]
        fn mass(&self) -> $t {
            self.mass
        }
        #[inline(always)]
        fn gravity(&self) -> $t {
            self.gravity
        }
        #[inline(always)]
        fn arm_length(&self) -> $t {
            self.arm_length
        }
        #[inline(always)]
        fn k_t(&self) -> $t {
            self.k_t
        }
        #[inline(always)]
        fn k_o(&self) -> $t {
            self.k_o
        }
        #[inline(always)]
        fn inertia(&self) -> [$t; 3] {
            self.inertia
        }
        #[inline(always)]
        fn drag(&self) -> [$t; 3] {
            self.drag
        }
    };
}

impl MassProperties<f64> for Vehicle {
    mass_properties_of_fields!(f64);
}

/// The numeric parameters of a [`Vehicle`] in another number type (one vehicle per lane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleCoeffs<T: Real> {
    /// m, kg.
    pub mass: T,
    /// g_I, m/s².
    pub gravity: T,
    /// l, m.
    pub arm_length: T,
    /// K_t, N.
    pub k_t: T,
    /// K_o, N·m.
    pub k_o: T,
    /// diag(I), kg·m².
    pub inertia: [T; 3],
    /// diag(k), N·s/m.
    pub drag: [T; 3],
}

impl VehicleCoeffs<F64x4> {
    /// Lane `i` holds `vehicles[i]`.
    pub fn lanes(vehicles: [&Vehicle; LANES]) -> Self {
        let lanes = |f: &dyn Fn(&Vehicle) -> f64| F64x4::from_fn(|i| f(vehicles[i]));
        Self {
            mass: lanes(&|v| v.mass),
            gravity: lanes(&|v| v.gravity),
            arm_length: lanes(&|v| v.arm_length),
            k_t: lanes(&|v| v.k_t),
            k_o: lanes(&|v| v.k_o),
            inertia: std::array::from_fn(|k| lanes(&|v| v.inertia[k])),
            drag: std::array::from_fn(|k| lanes(&|v| v.drag[k])),
        }
    }
}

impl<T: Real> MassProperties<T> for VehicleCoeffs<T> {
    mass_properties_of_fields!(T);
}

/// Eq. 11: thrust and torques of the four PWM signals (no clamping).
#[inline(always)]
pub fn wrench_from_pwm<T: Real>(vehicle: &impl MassProperties<T>, pwm: &Vector4<T>) -> Wrench<T> {
    let (kt, ko, l) = (vehicle.k_t(), vehicle.k_o(), vehicle.arm_length());
    Wrench {
        thrust: kt * (pwm[0] + pwm[1] + pwm[2] + pwm[3]),
        torque: Vector3::new(
            kt * l * (pwm[1] - pwm[3]),
            kt * l * (pwm[0] - pwm[2]),
            ko * (pwm[0] - pwm[1] + pwm[2] - pwm[3]),
        ),
    }
}

/// Inverse of eq. 11: the four PWM signals that produce a thrust and torque (closed form of the
/// inverse mixer matrix; no clamping).
#[inline(always)]
pub fn pwm_from_wrench<T: Real>(
    vehicle: &impl MassProperties<T>,
    wrench: &Wrench<T>,
) -> Vector4<T> {
    let (kt, ko, l) = (vehicle.k_t(), vehicle.k_o(), vehicle.arm_length());
    let (two, four) = (T::splat(2.0), T::splat(4.0));
    let t = wrench.thrust / (four * kt);
    let x = wrench.torque[0] / (two * kt * l);
    let y = wrench.torque[1] / (two * kt * l);
    let z = wrench.torque[2] / (four * ko);
    Vector4::new(t + y + z, t + x - z, t - y + z, t - x - z)
}

impl Vehicle {
    /// Inertia matrix I.
    pub fn inertia_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::from(self.inertia))
    }

    /// The mixer matrix of eq. 11: `[T, tau_x, tau_y, tau_z] = mixer * [u1, u2, u3, u4]`.
    pub fn mixer_matrix(&self) -> Matrix4<f64> {
        let (kt, ko, l) = (self.k_t, self.k_o, self.arm_length);
        Matrix4::new(
            kt,
            kt,
            kt,
            kt,
            0.0,
            kt * l,
            0.0,
            -kt * l,
            kt * l,
            0.0,
            -kt * l,
            0.0,
            ko,
            -ko,
            ko,
            -ko,
        )
    }

    /// Eq. 11: thrust and torques of the four PWM signals (no clamping): [`wrench_from_pwm`].
    pub fn wrench_from_pwm(&self, pwm: &Vector4<f64>) -> Wrench {
        wrench_from_pwm(self, pwm)
    }

    /// Inverse of eq. 11: [`pwm_from_wrench`].
    pub fn pwm_from_wrench(&self, wrench: &Wrench) -> Vector4<f64> {
        pwm_from_wrench(self, wrench)
    }

    /// The PWM at which the vehicle hovers: m g / (4 K_t).
    pub fn hover_pwm(&self) -> f64 {
        self.mass * self.gravity / (4.0 * self.k_t)
    }
}

/// Clamps each PWM signal to [0, 1] (the motors' admissible range) and reports which were clipped.
#[inline(always)]
pub fn saturate_pwm<T: Real>(pwm_cmd: &Vector4<T>) -> (Vector4<T>, [T::Mask; 4]) {
    let mut out = *pwm_cmd;
    let mut clipped = [T::Mask::default(); 4];
    for i in 0..4 {
        let c = pwm_cmd[i].clamp(T::zero(), T::one());
        clipped[i] = c.ne(pwm_cmd[i]);
        out[i] = c;
    }
    (out, clipped)
}

/// Sines and cosines of the Euler angles, computed once and shared by the functions of one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeTrig<T: Real = f64> {
    /// sin phi.
    pub sf: T,
    /// cos phi.
    pub cf: T,
    /// sin theta.
    pub st: T,
    /// cos theta.
    pub ct: T,
    /// sin psi.
    pub sp: T,
    /// cos psi.
    pub cp: T,
}

impl<T: Real> AttitudeTrig<T> {
    /// The sines and cosines of `[phi, theta, psi]`.
    #[inline(always)]
    pub fn new(attitude: &Vector3<T>) -> Self {
        let (sf, cf) = attitude[0].sin_cos();
        let (st, ct) = attitude[1].sin_cos();
        let (sp, cp) = attitude[2].sin_cos();
        Self {
            sf,
            cf,
            st,
            ct,
            sp,
            cp,
        }
    }

    /// The sines and cosines of roll and pitch only (`sp = 0`, `cp = 1`): enough for eq. 3, eq. 85
    /// and their derivatives, which do not depend on yaw.
    #[inline(always)]
    pub fn roll_pitch(phi: T, theta: T) -> Self {
        let (sf, cf) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        Self {
            sf,
            cf,
            st,
            ct,
            sp: T::zero(),
            cp: T::one(),
        }
    }

    /// The body z axis in the inertial frame: the third column of eq. 7.
    #[inline(always)]
    pub fn body_z_world(&self) -> Vector3<T> {
        Vector3::new(
            self.cf * self.st * self.cp + self.sf * self.sp,
            self.cf * self.st * self.sp - self.sf * self.cp,
            self.cf * self.ct,
        )
    }

    /// Eq. 3, W_B^I.
    #[inline(always)]
    pub fn euler_rates_from_body_rates(&self) -> Matrix3<T> {
        let (sf, cf, st, ct) = (self.sf, self.cf, self.st, self.ct);
        let tt = st / ct;
        let (zero, one) = (T::zero(), T::one());
        Matrix3::new(one, sf * tt, cf * tt, zero, cf, -sf, zero, sf / ct, cf / ct)
    }

    /// Eq. 85's matrix, the inverse of eq. 3.
    #[inline(always)]
    pub fn body_rates_from_euler_rates(&self) -> Matrix3<T> {
        let (sf, cf, st, ct) = (self.sf, self.cf, self.st, self.ct);
        let (zero, one) = (T::zero(), T::one());
        Matrix3::new(one, zero, -st, zero, cf, sf * ct, zero, -sf, cf * ct)
    }

    /// Time derivative of [`AttitudeTrig::body_rates_from_euler_rates`] along `Theta_dot`.
    #[inline(always)]
    pub fn body_rates_from_euler_rates_dot(&self, attitude_rate: &Vector3<T>) -> Matrix3<T> {
        let (sf, cf, st, ct) = (self.sf, self.cf, self.st, self.ct);
        let (df, dt) = (attitude_rate[0], attitude_rate[1]);
        let zero = T::zero();
        Matrix3::new(
            zero,
            zero,
            -ct * dt,
            zero,
            -sf * df,
            cf * ct * df - sf * st * dt,
            zero,
            -cf * df,
            -sf * ct * df - cf * st * dt,
        )
    }
}

/// Eq. 7: the rotation matrix R_B^I that maps body-frame vectors into the inertial frame,
/// `v_world = world_from_body(Theta) * v_body`, with Theta = [phi, theta, psi] (Z-Y-X order).
pub fn world_from_body(attitude: &Vector3<f64>) -> Matrix3<f64> {
    let AttitudeTrig {
        sf,
        cf,
        st,
        ct,
        sp,
        cp,
    } = AttitudeTrig::new(attitude);
    Matrix3::new(
        ct * cp,
        sf * st * cp - cf * sp,
        cf * st * cp + sf * sp,
        ct * sp,
        sf * st * sp + cf * cp,
        cf * st * sp - sf * cp,
        -st,
        sf * ct,
        cf * ct,
    )
}

/// Eq. 3: W_B^I, the map from body rates to Euler-angle rates, `Theta_dot = W(Theta) omega`.
/// Singular at |theta| = pi/2 (Assumption 1).
pub fn euler_rates_from_body_rates(attitude: &Vector3<f64>) -> Matrix3<f64> {
    AttitudeTrig::new(attitude).euler_rates_from_body_rates()
}

/// Eq. 85: the inverse of eq. 3, `omega = W^-1(Theta) Theta_dot`.
pub fn body_rates_from_euler_rates(attitude: &Vector3<f64>) -> Matrix3<f64> {
    AttitudeTrig::new(attitude).body_rates_from_euler_rates()
}

/// Time derivative of `body_rates_from_euler_rates(Theta)` along `Theta_dot`.
pub fn body_rates_from_euler_rates_dot(
    attitude: &Vector3<f64>,
    attitude_rate: &Vector3<f64>,
) -> Matrix3<f64> {
    AttitudeTrig::new(attitude).body_rates_from_euler_rates_dot(attitude_rate)
}

/// Eq. 6: resultant of lift and gravity in the inertial frame, F = R_B^I z_u T - z_u m g_I. It takes
/// the attitude's sines and cosines rather than the angles because the plant and the controller
/// compute them once per instant and share them; this is the one place the force is written.
#[inline(always)]
pub fn resultant_force_world<T: Real>(
    vehicle: &impl MassProperties<T>,
    trig: &AttitudeTrig<T>,
    thrust: T,
) -> Vector3<T> {
    trig.body_z_world() * thrust
        - Vector3::new(T::zero(), T::zero(), vehicle.mass() * vehicle.gravity())
}

/// The aerodynamic force of the air-relative velocity `v - wind` beyond eq. 12's linear drag of
/// the ground velocity `-k v` (which the plant applies already), N, world frame:
/// `k (wind) - ½ rho C_D A |v - wind| (v - wind)`. With the linear drag, the total is
/// `-k (v - wind) - ½ rho C_D A |v - wind| (v - wind)`: the drag of the air-relative velocity.
pub fn wind_force_world(
    vehicle: &Vehicle,
    velocity: &Vector3<f64>,
    wind: &Vector3<f64>,
) -> Vector3<f64> {
    let linear = Vector3::new(
        vehicle.drag[0] * wind[0],
        vehicle.drag[1] * wind[1],
        vehicle.drag[2] * wind[2],
    );
    match vehicle.drag_area {
        Some(area) => {
            let air = velocity - wind;
            linear - air * (0.5 * AIR_DENSITY * area * air.norm())
        }
        None => linear,
    }
}

/// Eq. 12's drift f_1 acceleration rows: -k v / m.
#[inline(always)]
pub fn drag_acceleration<T: Real>(
    vehicle: &impl MassProperties<T>,
    velocity: &Vector3<T>,
) -> Vector3<T> {
    let (drag, mass) = (vehicle.drag(), vehicle.mass());
    Vector3::new(
        -drag[0] * velocity[0] / mass,
        -drag[1] * velocity[1] / mass,
        -drag[2] * velocity[2] / mass,
    )
}

/// Eq. 13's drift f_2 rate rows: the gyroscopic term -I^-1 (omega x I omega) for diagonal I.
#[inline(always)]
pub fn gyroscopic_acceleration<T: Real>(
    vehicle: &impl MassProperties<T>,
    w: &Vector3<T>,
) -> Vector3<T> {
    let [ixx, iyy, izz] = vehicle.inertia();
    Vector3::new(
        w[1] * w[2] * (iyy - izz) / ixx,
        w[0] * w[2] * (izz - ixx) / iyy,
        w[0] * w[1] * (ixx - iyy) / izz,
    )
}

/// Derivative of the rigid-body state, eqs. 1, 2, 4, 5, under a rotor wrench and the compound
/// disturbances `d_p` (force, inertial frame) and `d_a` (torque, body frame).
pub fn rigid_body_derivative(
    vehicle: &Vehicle,
    x: &RigidBodyState,
    wrench: &Wrench,
    d_p: &Vector3<f64>,
    d_a: &Vector3<f64>,
) -> RigidBodyState {
    rigid_body_derivative_trig(
        vehicle,
        x,
        &AttitudeTrig::new(&x.attitude),
        wrench,
        d_p,
        d_a,
    )
}

/// [`rigid_body_derivative`] with the sines and cosines of `x.attitude` already computed (the closed
/// loop shares them with the controller).
#[inline(always)]
pub fn rigid_body_derivative_trig<T: Real>(
    vehicle: &impl MassProperties<T>,
    x: &RigidBodyState<T>,
    trig: &AttitudeTrig<T>,
    wrench: &Wrench<T>,
    d_p: &Vector3<T>,
    d_a: &Vector3<T>,
) -> RigidBodyState<T> {
    let force = resultant_force_world(vehicle, trig, wrench.thrust);
    let accel = drag_acceleration(vehicle, &x.velocity) + (force + d_p) / vehicle.mass();
    let w = &x.body_rates;
    let inertia = vehicle.inertia();
    let inv_i = Vector3::new(
        T::one() / inertia[0],
        T::one() / inertia[1],
        T::one() / inertia[2],
    );
    let rates_dot =
        gyroscopic_acceleration(vehicle, w) + (wrench.torque + d_a).component_mul(&inv_i);
    RigidBodyState {
        position: x.velocity,
        velocity: accel,
        attitude: trig.euler_rates_from_body_rates() * w,
        body_rates: rates_dot,
    }
}
