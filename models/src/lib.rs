//! models: the seed paper's models (and more) as `.servo` files, read by the CLI
//! (`servo analyze models/<name>.servo`) and, from issue 4, compiled through the
//! `servo_model!` macro on top of `servo-runtime`.
//!
//! | file | model | seed |
//! |---|---|---|
//! | `mass_on_car.servo` | mass-on-car, minimal coordinates, explicit form | Sect. 4.1, Eqs. 4.1–4.5 |
//! | `mass_on_car_redundant.servo` | mass-on-car, redundant coordinates with the inclined-plane constraint | Eqs. 4.8–4.17 |
//! | `mass_on_car_extended.servo` | extended mass-on-car | Sect. 4.2, Eqs. 4.21–4.25 |
//! | `mass_on_car_lever.servo` | mass-on-car with the output z = x1 + c s1: non-minimum phase for c > 1 (zeros 5 and −1 at the defaults) | beyond the seed |
//! | `chain.servo` | f-mass chain, `const f` | Sect. 4.3, Eqs. 4.54–4.61 |
//! | `chain_collocated.servo` | the damped chain with the output at the driven mass | beyond the seed |
//! | `actuator_force.servo`, `actuator_velocity{0,1,2}.servo` | single mass with force or velocity-controlled actuators | Sect. 4.4 |
//! | `crane.servo` | planar overhead crane, redundant coordinates | the seed's reference example (Sect. 3.2) |
//! | `passive_arm.servo` | planar two-link arm with a passive spring joint, written with bodies | beyond the seed |
//! | `rotary_pendulum.servo` | rotary (Furuta) pendulum, a spatial body and a point load | beyond the seed |
//!
//! Each file is compiled here by `servo_model!(file = "...")` into its parameter struct
//! (e.g. [`MassOnCar`]) and one type per formulation ([`MassOnCarOriginal`], …) implementing
//! [`servo_runtime::Dae`]; the analysis at the default parameters is in each type's
//! documentation and in its `ANALYSIS` constant.
#![no_std]

use servo_derive::servo_model;

servo_model!(file = "mass_on_car.servo");
servo_model!(file = "mass_on_car_redundant.servo");
servo_model!(file = "mass_on_car_extended.servo");
servo_model!(file = "mass_on_car_lever.servo");
servo_model!(file = "chain.servo");
servo_model!(file = "chain_collocated.servo");
servo_model!(file = "actuator_force.servo");
servo_model!(file = "actuator_velocity0.servo");
servo_model!(file = "actuator_velocity1.servo");
servo_model!(file = "actuator_velocity2.servo");
servo_model!(file = "crane.servo");
servo_model!(file = "passive_arm.servo");
servo_model!(file = "rotary_pendulum.servo");
