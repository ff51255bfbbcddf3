fn main() {}

servo_derive::servo_model! {
    model M {
        parameters { m = 1.0, d = 0.5 }
        coordinates { x }
        inputs { F }
        kinetic_energy = m / 2 * der(x)^2;
        dissipation = d / 2 * der(m)^2;
        generalized_forces { x = F }
        outputs { z = x }
    }
}
