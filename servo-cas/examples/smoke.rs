fn main() {
    let mut c = servo_cas::Cas::new();
    for s in ["m1 + m2*cos(alpha)^2", "x + x", "x*x", "2*(x+y) - 2*y", "a - (a + b)", "sqrt(8)", "1/sqrt(2)", "sin(pi/4)^2",
              "cos(pi/2)", "-x^2", "x/(a+b)", "3*x/2 - y", "sqrt(2)*sqrt(2)", "sin(-x)", "cos(x - y) - cos(y - x)", "(x^2)^(1/2)",
              "tan(pi/2)", "0.5*m*v^2", "x^-2", "2^3^2", "exp(ln(x))", "(-8)^(1/3)", "sin(7*pi/6)", "cos(-3*pi/4)", "x[10] + x[2]", "der(x1)*k", "1/(2*x)", "x^(1/3)*x^(2/3)", "abs(-2*x)","(4*x)^(1/2)", "-(x+1)^2"] {
        let e = c.parse(s).unwrap();
        let p = c.print(e);
        let back = c.parse(&p).unwrap();
        println!("{s:30} => {p:30} roundtrip={}", back == e);
    }
    let e = c.parse("m/2*v^2 + k*x^2/2 + sin(x)*v").unwrap();
    let v = c.symbol("v");
    let d = c.diff(e, v);
    println!("d/dv = {}", c.print(d));
    let x = c.symbol("x");
    let d = c.diff(e, x);
    println!("d/dx = {}", c.print(d));
}
