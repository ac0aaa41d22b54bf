//! Mecanum wheels: inverse kinematics and the slip contact (docs/MODELS.md section 6).
//!
//! Each wheel drives along the body's x axis at its rim speed r w. Its rollers, whose axles make
//! the roller angle with the wheel axle, spin freely in one floor direction `free` and cannot
//! roll along their own axle `grip`. At the contact, the chassis velocity minus the wheel's
//! rolling velocity, projected on `grip`, is the slip velocity; traction opposes it, grows
//! linearly up to `slip_velocity_scale_mps` and saturates at mu N. Along `free` only the
//! rollers' rolling resistance acts (at most c_rr N).
//!
//! Both are solved at the velocity level, like rapier's own friction: sequential impulses,
//! each step, with the traction as a soft constraint (implicit in the slip, so stiff traction
//! cannot oscillate) and every accumulated impulse clamped to its force limit times dt.
//! N = m g / 4 on every wheel (a rigid, level chassis).
use super::params::WheelParams;
use crate::motion::BodyVelocity;

/// Standard gravity, m/s^2.
pub const G_MPS2: f64 = 9.80665;

/// Sequential-impulse passes per physics step (4 wheels x 2 directions each pass).
const SOLVER_ITERATIONS: usize = 6;

#[derive(Debug, Clone, Copy)]
struct Contact {
    /// Wheel centre relative to the chassis origin (for kinematics).
    x_m: f64,
    y_m: f64,
    /// Wheel centre relative to the centre of mass (for dynamics).
    rx_m: f64,
    ry_m: f64,
    radius_m: f64,
    /// Unit vector along the roller axle (the direction that grips).
    grip: [f64; 2],
    /// Unit vector in which the rollers spin freely.
    free: [f64; 2],
    /// tan of the angle between `grip` and the body x axis.
    tan_beta: f64,
    inv_mass_grip: f64,
    /// The effective mass along the free direction.
    mass_free: f64,
    /// What a unit impulse along `grip` does: the body velocity (x, y) and yaw rate it adds.
    grip_effect: [f64; 3],
    /// What a unit impulse along `free` does.
    free_effect: [f64; 3],
}

/// The four Mecanum wheels of one robot and their contact with the floor.
#[derive(Debug, Clone)]
pub struct MecanumDrive {
    contacts: [Contact; 4],
    inv_mass: f64,
    traction_limit_n: f64,
    /// Softness of the traction constraint times dt: slip_scale / (mu N).
    traction_compliance: f64,
    rolling_limit_n: f64,
}

/// What the contact solver did in one step, per wheel (FL, FR, RL, RR).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactReport {
    /// Slip velocity along the roller axle after the solve, m/s.
    pub slip_mps: [f64; 4],
    /// Traction force along the roller axle, N.
    pub traction_n: [f64; 4],
    /// Whether traction hit mu N (the wheel skids).
    pub saturated: [bool; 4],
}

impl MecanumDrive {
    /// `wheels` are (x, y, radius) in the chassis frame in the order FL, FR, RL, RR; `com` is the
    /// centre of mass in the chassis frame.
    pub fn new(
        wheels: [(f64, f64, f64); 4],
        com: [f64; 2],
        mass_kg: f64,
        inertia_kgm2: f64,
        params: &WheelParams,
    ) -> Self {
        let alpha = params.roller_angle_rad;
        // FL and RR rollers lean one way, FR and RL the other (the "X" pattern seen from above).
        let betas = [-alpha, alpha, alpha, -alpha];
        let contacts = std::array::from_fn(|i| {
            let (x, y, r) = wheels[i];
            let beta = betas[i];
            let grip = [beta.cos(), beta.sin()];
            let free = [-beta.sin(), beta.cos()];
            let (rx, ry) = (x - com[0], y - com[1]);
            let arm = |d: [f64; 2]| rx * d[1] - ry * d[0];
            let inv_m = |d: [f64; 2]| 1.0 / mass_kg + arm(d).powi(2) / inertia_kgm2;
            let effect = |d: [f64; 2]| [d[0] / mass_kg, d[1] / mass_kg, arm(d) / inertia_kgm2];
            Contact {
                x_m: x,
                y_m: y,
                rx_m: rx,
                ry_m: ry,
                radius_m: r,
                grip,
                free,
                tan_beta: beta.tan(),
                inv_mass_grip: inv_m(grip),
                mass_free: 1.0 / inv_m(free),
                grip_effect: effect(grip),
                free_effect: effect(free),
            }
        });
        let normal_n = mass_kg * G_MPS2 / 4.0;
        let traction_limit_n = params.mu_traction * normal_n;
        MecanumDrive {
            contacts,
            inv_mass: 1.0 / mass_kg,
            traction_limit_n,
            traction_compliance: params.slip_velocity_scale_mps / traction_limit_n,
            rolling_limit_n: params.rolling_resistance * normal_n,
        }
    }

    /// Wheel speeds (rad/s, FL, FR, RL, RR) that produce a body velocity without slip.
    /// With wheels at (+-lx, +-ly) and 45-degree rollers this is docs/MODELS.md's
    /// wFL = (vx - vy - l wz) / r, wFR = (vx + vy + l wz) / r, wRL = (vx + vy - l wz) / r,
    /// wRR = (vx - vy + l wz) / r, l = lx + ly.
    pub fn inverse_kinematics(&self, v: BodyVelocity) -> [f64; 4] {
        std::array::from_fn(|i| {
            let c = &self.contacts[i];
            let vcx = v.vx_mps - v.wz_radps * c.y_m;
            let vcy = v.vy_mps + v.wz_radps * c.x_m;
            (vcx + c.tan_beta * vcy) / c.radius_m
        })
    }

    /// Body velocity (chassis origin) that wheel speeds produce without slip (least squares over
    /// the four wheels; exact for a consistent set).
    pub fn forward_kinematics(&self, wheel_rad_s: [f64; 4]) -> BodyVelocity {
        // Rows: r w_i = vx + tan_i vy + (tan_i x_i - y_i) wz. Solve the 3x3 normal equations.
        let mut ata = [[0.0f64; 3]; 3];
        let mut atb = [0.0f64; 3];
        for (c, &w) in self.contacts.iter().zip(wheel_rad_s.iter()) {
            let row = [1.0, c.tan_beta, c.tan_beta * c.x_m - c.y_m];
            let b = c.radius_m * w;
            for i in 0..3 {
                atb[i] += row[i] * b;
                for j in 0..3 {
                    ata[i][j] += row[i] * row[j];
                }
            }
        }
        let m = nalgebra::Matrix3::from_fn(|i, j| ata[i][j]);
        let sol = m
            .lu()
            .solve(&nalgebra::Vector3::new(atb[0], atb[1], atb[2]))
            .unwrap_or_else(nalgebra::Vector3::zeros);
        BodyVelocity::new(sol[0], sol[1], sol[2])
    }

    /// Solves the four wheel contacts for one step of `dt_s`. `v` is the centre-of-mass velocity
    /// in the body frame and `wz` the yaw rate; both are updated in place. Returns what happened.
    pub fn solve_contacts(
        &self,
        v: &mut [f64; 2],
        wz: &mut f64,
        wheel_rad_s: [f64; 4],
        dt_s: f64,
    ) -> ContactReport {
        let gamma = self.traction_compliance / dt_s;
        let traction_max = self.traction_limit_n * dt_s;
        let rolling_max = self.rolling_limit_n * dt_s;
        let mut grip_impulse = [0.0f64; 4];
        let mut free_impulse = [0.0f64; 4];
        // Per wheel, once a step: the soft constraint's effective mass and the rollers' rim speed.
        let grip_mass: [f64; 4] =
            std::array::from_fn(|i| 1.0 / (self.contacts[i].inv_mass_grip + gamma));
        let rim: [f64; 4] = std::array::from_fn(|i| self.contacts[i].radius_m * wheel_rad_s[i]);
        let (mut vx, mut vy, mut w) = (v[0], v[1], *wz);
        for _ in 0..SOLVER_ITERATIONS {
            for i in 0..4 {
                let c = &self.contacts[i];
                // Chassis velocity at the wheel minus the wheel's rolling velocity (body x).
                let (rel_x, rel_y) = (vx - w * c.ry_m - rim[i], vy + w * c.rx_m);
                // Traction along the roller axle: soft constraint slip + gamma * lambda = 0.
                let slip = rel_x * c.grip[0] + rel_y * c.grip[1];
                let delta = -(slip + gamma * grip_impulse[i]) * grip_mass[i];
                let total = (grip_impulse[i] + delta).clamp(-traction_max, traction_max);
                let d = total - grip_impulse[i];
                grip_impulse[i] = total;
                vx += c.grip_effect[0] * d;
                vy += c.grip_effect[1] * d;
                w += c.grip_effect[2] * d;

                // Rolling resistance along the free direction: a hard constraint, a small limit.
                let (rel_x, rel_y) = (vx - w * c.ry_m - rim[i], vy + w * c.rx_m);
                let spin = rel_x * c.free[0] + rel_y * c.free[1];
                let delta = -spin * c.mass_free;
                let total = (free_impulse[i] + delta).clamp(-rolling_max, rolling_max);
                let d = total - free_impulse[i];
                free_impulse[i] = total;
                vx += c.free_effect[0] * d;
                vy += c.free_effect[1] * d;
                w += c.free_effect[2] * d;
            }
        }
        (v[0], v[1], *wz) = (vx, vy, w);
        let contact_velocity = |v: &[f64; 2], wz: f64, c: &Contact, w: f64| {
            [v[0] - wz * c.ry_m - c.radius_m * w, v[1] + wz * c.rx_m]
        };
        let mut report = ContactReport::default();
        for i in 0..4 {
            let c = &self.contacts[i];
            let rel = contact_velocity(v, *wz, c, wheel_rad_s[i]);
            report.slip_mps[i] = rel[0] * c.grip[0] + rel[1] * c.grip[1];
            report.traction_n[i] = grip_impulse[i] / dt_s;
            report.saturated[i] = grip_impulse[i].abs() >= traction_max * (1.0 - 1e-9);
        }
        report
    }

    /// The highest acceleration friction allows straight ahead, (mu cos a + c_rr sin a) g for
    /// roller angle a: each wheel pushes along its roller axle (at most mu N) and, while its
    /// rollers are dragged, along the free direction (at most c_rr N). Below mu g: 0.79 mu g for
    /// the shipped robot.
    pub fn max_forward_acceleration_mps2(&self) -> f64 {
        let c = &self.contacts[0];
        4.0 * (self.traction_limit_n * c.grip[0].abs() + self.rolling_limit_n * c.free[0].abs())
            * self.inv_mass
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> WheelParams {
        WheelParams {
            roller_angle_rad: std::f64::consts::FRAC_PI_4,
            mu_traction: 0.7,
            slip_velocity_scale_mps: 0.02,
            rolling_resistance: 0.08,
            radius_m: None,
        }
    }

    fn drive() -> MecanumDrive {
        let (lx, ly, r) = (0.07, 0.095, 0.03);
        MecanumDrive::new(
            [(lx, ly, r), (lx, -ly, r), (-lx, ly, r), (-lx, -ly, r)],
            [0.0, 0.0],
            1.25,
            0.01,
            &params(),
        )
    }

    #[test]
    fn inverse_kinematics_matches_models_md() {
        let d = drive();
        let (l, r) = (0.07 + 0.095, 0.03);
        let (vx, vy, wz) = (0.2, -0.1, 0.5);
        let w = d.inverse_kinematics(BodyVelocity::new(vx, vy, wz));
        let expect = [
            (vx - vy - l * wz) / r,
            (vx + vy + l * wz) / r,
            (vx + vy - l * wz) / r,
            (vx - vy + l * wz) / r,
        ];
        for i in 0..4 {
            assert!(
                (w[i] - expect[i]).abs() < 1e-12,
                "{i}: {} vs {}",
                w[i],
                expect[i]
            );
        }
        let back = d.forward_kinematics(w);
        assert!((back.vx_mps - vx).abs() < 1e-12);
        assert!((back.vy_mps - vy).abs() < 1e-12);
        assert!((back.wz_radps - wz).abs() < 1e-12);
    }

    #[test]
    fn consistent_wheel_speeds_need_no_traction() {
        let d = drive();
        let cmd = BodyVelocity::new(0.2, 0.0, 0.0);
        let w = d.inverse_kinematics(cmd);
        let mut v = [0.2, 0.0];
        let mut wz = 0.0;
        let rep = d.solve_contacts(&mut v, &mut wz, w, 0.005);
        assert!(rep.slip_mps.iter().all(|s| s.abs() < 1e-12));
        assert!((v[0] - 0.2).abs() < 1e-12 && v[1].abs() < 1e-12 && wz.abs() < 1e-12);
    }
}
