fn main() {}

servo_derive::servo_model! {
    model M {
        parameters { l = 1 }
        coordinates { x }
        inputs { F }
        point cart { mass = 1, position = (x, 0) }
        body base { mass = 5, inertia = 1, position = (0, l), angle = 0 }
        generalized_forces { x = F }
        outputs { z = x }
    }
}
