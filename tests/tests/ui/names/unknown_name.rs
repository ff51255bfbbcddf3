fn main() {}

servo_derive::servo_model! {
    model M {
        parameters { m = 1.0 }
        coordinates { x }
        inputs { F }
        kinetic_energy = mm / 2 * der(x)^2;
        generalized_forces { x = F }
        outputs { z = x }
    }
}
