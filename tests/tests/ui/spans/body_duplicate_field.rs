fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { a }
        inputs { T }
        body link { mass = 1, mass = 2, inertia = 0.1, position = (cos(a), sin(a)), angle = a }
        generalized_forces { a = T }
        outputs { z = a }
    }
}
