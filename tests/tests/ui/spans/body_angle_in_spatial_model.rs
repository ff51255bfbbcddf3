fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { a }
        inputs { T }
        body link { mass = 1, inertia = (1, 1, 1), position = (cos(a), sin(a), 0), angle = a }
        generalized_forces { a = T }
        outputs { z = a }
    }
}
