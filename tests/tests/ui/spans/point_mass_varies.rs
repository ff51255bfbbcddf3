fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x }
        inputs { F }
        point p { mass = 1 + x^2, position = (x, 0) }
        generalized_forces { x = F }
        outputs { z = x }
    }
}
