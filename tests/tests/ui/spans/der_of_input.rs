fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x }
        inputs { F }
        kinetic_energy = der(x)^2 / 2;
        generalized_forces { x = F + der(F) }
        outputs { z = x }
    }
}
