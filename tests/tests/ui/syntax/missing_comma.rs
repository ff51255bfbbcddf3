fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x1 s1 }
        inputs { F }
        kinetic_energy = der(x1)^2 / 2 + der(s1)^2 / 2;
        generalized_forces { x1 = F }
        outputs { z = x1 }
    }
}
