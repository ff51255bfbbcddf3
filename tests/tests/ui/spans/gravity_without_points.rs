fn main() {}

servo_derive::servo_model! {
    model M {
        parameters { g = 9.81 }
        coordinates { x }
        inputs { F }
        kinetic_energy = der(x)^2 / 2;
        gravity = (0, -g);
        generalized_forces { x = F }
        outputs { z = x }
    }
}
