fn main() {}

servo_derive::servo_model! {
    model M {
        parameters { m = , k = 5 }
        coordinates { x }
        inputs { F }
        kinetic_energy = m / 2 * der(x)^2;
        generalized_forces { x = F }
        outputs { z = x }
    }
}
