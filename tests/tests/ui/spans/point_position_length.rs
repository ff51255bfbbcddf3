fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x }
        inputs { F }
        point p { mass = 1, position = (x, 0, 0, 1) }
        generalized_forces { x = F }
        outputs { z = x }
    }
}
