fn main() {}

servo_derive::servo_model! {
    model M {
        parameters { m = 1.0 }
        coordinates { x, m }
        inputs { F }
        kinetic_energy = der(x)^2 / 2;
        generalized_forces { x = F }
        outputs { z = x }
    }
}
