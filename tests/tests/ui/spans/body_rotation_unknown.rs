fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { a }
        inputs { T }
        body disc { mass = 1, inertia = (1, 1, 2), position = (0, 0, 1), rotation = rotz(a) * rot(a) }
        generalized_forces { a = T }
        outputs { z = a }
    }
}
