fn main() {}

servo_derive::servo_model! {
    model M {
        parameters { k = 1.0 }
        coordinates { x }
        inputs { F }
        kinetic_energy = der(x)^2 / 2;
        generalized_forces { k = F }
        outputs { z = x }
    }
}
