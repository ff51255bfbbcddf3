fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x1, x2 }
        inputs { F }
        kinetic_energy = der(x1)^2 / 2 + der(x2)^2 / 2;
        generalized_forces { x1 = F }
        outputs { z1 = x1, z2 = x2 }
    }
}
