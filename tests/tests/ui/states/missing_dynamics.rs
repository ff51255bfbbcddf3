fn main() {}

servo_derive::servo_model! {
    model M {
        states { x1, w }
        inputs { u }
        dynamics { der(x1) = w }
        outputs { z = x1 }
    }
}
