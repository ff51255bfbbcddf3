fn main() {}

servo_derive::servo_model! {
    /// The passive arm with its torque left out of the generalized forces.
    model PassiveArm {
        parameters { m1 = 1, m2 = 1, l1 = 1, l2 = 1, J1 = 0.1, J2 = 0.1, k = 10, d = 0.5, g = 9.81 }
        coordinates { a, b }
        inputs { T }
        body link1 { mass = m1, inertia = J1, position = (l1/2*cos(a), l1/2*sin(a)), angle = a }
        body link2 { mass = m2, inertia = J2,
                     position = (l1*cos(a) + l2/2*cos(a+b), l1*sin(a) + l2/2*sin(a+b)), angle = a + b }
        gravity = (0, -g);
        potential_energy = k/2*b^2;
        dissipation = d/2*der(b)^2;
        generalized_forces { a = 0 }
        outputs { z = l1*a + l2*(a + b) }
    }
}
