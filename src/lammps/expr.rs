//! LAMMPS's input-line substitution and equal-style arithmetic (LAMMPS doc
//! "Parsing rules" and "variable"): `$x` and `${name}` replaced by the
//! variable's value, `$(expr)` by the expression's value, then the words of
//! the line; `equal` variables hold a formula evaluated when referenced.
//!
//! Formulas: numbers, `+ - * / ^ %`, unary minus and `!`, comparisons and
//! `&& ||` (as 0/1), parentheses, `v_name`, the constants `PI`, the math
//! functions `sqrt exp ln log abs sin cos tan asin acos atan atan2 floor
//! ceil round`, `min(a,b) max(a,b)`. Anything else (thermo keywords, computes
//! `c_`, fixes `f_`, atom values) is refused by name.

use std::collections::BTreeMap;

/// A deck's variables: name → (style, value or formula).
#[derive(Clone, Debug, Default)]
pub struct Vars {
    pub map: BTreeMap<String, (String, String)>,
}

impl Vars {
    /// The value of variable `name` as text (an `equal` formula evaluated).
    pub fn value(&self, name: &str, depth: usize) -> Result<String, String> {
        let Some((style, v)) = self.map.get(name) else {
            return Err(format!("variable `{name}` is not defined"));
        };
        match style.as_str() {
            "equal" => Ok(fmt_num(self.eval(v, depth + 1)?)),
            "atom" => Err(format!("`{name}` is an atom-style variable (a per-particle formula): not translated")),
            _ => Ok(v.clone()),
        }
    }

    /// Evaluates an equal-style formula.
    pub fn eval(&self, text: &str, depth: usize) -> Result<f64, String> {
        if depth > 64 {
            return Err("variables refer to each other in a loop".into());
        }
        let toks = lex(text)?;
        let mut p = Parser { toks: &toks, k: 0, vars: self, depth };
        let v = p.or()?;
        if p.k != toks.len() {
            return Err(format!("cannot read `{text}` as a formula (stopped at `{}`)", toks[p.k].text()));
        }
        Ok(v)
    }

    /// `$x`, `${name}` and `$(expr)` replaced in `line` (before it is split
    /// into words; not inside quotes).
    pub fn substitute(&self, line: &str) -> Result<String, String> {
        let c: Vec<char> = line.chars().collect();
        let mut out = String::new();
        let mut k = 0;
        let mut quote: Option<char> = None;
        while k < c.len() {
            let ch = c[k];
            if let Some(q) = quote {
                if ch == q {
                    quote = None;
                }
                out.push(ch);
                k += 1;
                continue;
            }
            if ch == '"' || ch == '\'' {
                quote = Some(ch);
                out.push(ch);
                k += 1;
                continue;
            }
            if ch != '$' || k + 1 >= c.len() {
                out.push(ch);
                k += 1;
                continue;
            }
            match c[k + 1] {
                '{' => {
                    let end = (k + 2..c.len()).find(|&j| c[j] == '}').ok_or("unterminated `${`")?;
                    let name: String = c[k + 2..end].iter().collect();
                    out += &self.value(&name, 0)?;
                    k = end + 1;
                }
                '(' => {
                    let mut depth = 0;
                    let mut end = None;
                    for (j, &x) in c.iter().enumerate().skip(k + 1) {
                        if x == '(' {
                            depth += 1;
                        } else if x == ')' {
                            depth -= 1;
                            if depth == 0 {
                                end = Some(j);
                                break;
                            }
                        }
                    }
                    let end = end.ok_or("unterminated `$(`")?;
                    let e: String = c[k + 2..end].iter().collect();
                    out += &fmt_num(self.eval(&e, 0)?);
                    k = end + 1;
                }
                x => {
                    out += &self.value(&x.to_string(), 0)?;
                    k += 2;
                }
            }
        }
        Ok(out)
    }
}

/// A number as LAMMPS substitutes an equal-style value: C's `%.15g`.
pub fn fmt_num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let e = format!("{x:.14e}");
    let (mant, exp) = e.split_once('e').unwrap_or((&e, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let trim = |s: String| -> String {
        if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
    };
    if (-5..15).contains(&exp) {
        trim(format!("{x:.*}", (14 - exp).max(0) as usize))
    } else {
        format!("{}e{}{:02}", trim(mant.to_string()), if exp < 0 { '-' } else { '+' }, exp.abs())
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64),
    Name(String),
    Op(String),
}

impl Tok {
    fn text(&self) -> String {
        match self {
            Tok::Num(x) => x.to_string(),
            Tok::Name(s) | Tok::Op(s) => s.clone(),
        }
    }
}

fn lex(s: &str) -> Result<Vec<Tok>, String> {
    let c: Vec<char> = s.chars().collect();
    let mut out = Vec::new();
    let mut k = 0;
    while k < c.len() {
        let ch = c[k];
        if ch.is_whitespace() {
            k += 1;
        } else if ch.is_ascii_digit() || (ch == '.' && c.get(k + 1).is_some_and(|d| d.is_ascii_digit())) {
            let start = k;
            while k < c.len() && (c[k].is_ascii_digit() || c[k] == '.') {
                k += 1;
            }
            if k < c.len() && (c[k] == 'e' || c[k] == 'E') {
                let mut j = k + 1;
                if j < c.len() && (c[j] == '+' || c[j] == '-') {
                    j += 1;
                }
                if j < c.len() && c[j].is_ascii_digit() {
                    k = j;
                    while k < c.len() && c[k].is_ascii_digit() {
                        k += 1;
                    }
                }
            }
            let t: String = c[start..k].iter().collect();
            out.push(Tok::Num(t.parse().map_err(|_| format!("`{t}` is not a number"))?));
        } else if ch.is_alphabetic() || ch == '_' {
            let start = k;
            while k < c.len() && (c[k].is_alphanumeric() || c[k] == '_' || c[k] == '[' || c[k] == ']') {
                k += 1;
            }
            out.push(Tok::Name(c[start..k].iter().collect()));
        } else {
            let two: String = c[k..(k + 2).min(c.len())].iter().collect();
            if ["<=", ">=", "==", "!=", "&&", "||"].contains(&two.as_str()) {
                out.push(Tok::Op(two));
                k += 2;
            } else if "+-*/^%()<>!,".contains(ch) {
                out.push(Tok::Op(ch.to_string()));
                k += 1;
            } else {
                return Err(format!("unexpected `{ch}` in a formula"));
            }
        }
    }
    Ok(out)
}

struct Parser<'a> {
    toks: &'a [Tok],
    k: usize,
    vars: &'a Vars,
    depth: usize,
}

impl Parser<'_> {
    fn peek_op(&self, op: &str) -> bool {
        matches!(self.toks.get(self.k), Some(Tok::Op(o)) if o == op)
    }
    fn eat(&mut self, op: &str) -> bool {
        let m = self.peek_op(op);
        if m {
            self.k += 1;
        }
        m
    }
    fn or(&mut self) -> Result<f64, String> {
        let mut a = self.and()?;
        while self.eat("||") {
            let b = self.and()?;
            a = ((a != 0.0) || (b != 0.0)) as i32 as f64;
        }
        Ok(a)
    }
    fn and(&mut self) -> Result<f64, String> {
        let mut a = self.cmp()?;
        while self.eat("&&") {
            let b = self.cmp()?;
            a = ((a != 0.0) && (b != 0.0)) as i32 as f64;
        }
        Ok(a)
    }
    fn cmp(&mut self) -> Result<f64, String> {
        let a = self.sum()?;
        for op in ["<=", ">=", "==", "!=", "<", ">"] {
            if self.eat(op) {
                let b = self.sum()?;
                let r = match op {
                    "<=" => a <= b,
                    ">=" => a >= b,
                    "==" => a == b,
                    "!=" => a != b,
                    "<" => a < b,
                    _ => a > b,
                };
                return Ok(r as i32 as f64);
            }
        }
        Ok(a)
    }
    fn sum(&mut self) -> Result<f64, String> {
        let mut a = self.product()?;
        loop {
            if self.eat("+") {
                a += self.product()?;
            } else if self.eat("-") {
                a -= self.product()?;
            } else {
                return Ok(a);
            }
        }
    }
    fn product(&mut self) -> Result<f64, String> {
        let mut a = self.unary()?;
        loop {
            if self.eat("*") {
                a *= self.unary()?;
            } else if self.eat("/") {
                let b = self.unary()?;
                if b == 0.0 {
                    return Err("division by zero".into());
                }
                a /= b;
            } else if self.eat("%") {
                a %= self.unary()?;
            } else {
                return Ok(a);
            }
        }
    }
    fn unary(&mut self) -> Result<f64, String> {
        if self.eat("-") {
            return Ok(-self.unary()?);
        }
        if self.eat("!") {
            return Ok((self.unary()? == 0.0) as i32 as f64);
        }
        self.power()
    }
    fn power(&mut self) -> Result<f64, String> {
        let a = self.atom()?;
        if self.eat("^") {
            // Right-associative, binding tighter than unary minus on its left.
            let b = self.unary()?;
            return Ok(a.powf(b));
        }
        Ok(a)
    }
    fn atom(&mut self) -> Result<f64, String> {
        match self.toks.get(self.k).cloned() {
            Some(Tok::Num(x)) => {
                self.k += 1;
                Ok(x)
            }
            Some(Tok::Op(o)) if o == "(" => {
                self.k += 1;
                let v = self.or()?;
                if !self.eat(")") {
                    return Err("missing `)`".into());
                }
                Ok(v)
            }
            Some(Tok::Name(n)) => {
                self.k += 1;
                if self.eat("(") {
                    let mut args = vec![self.or()?];
                    while self.eat(",") {
                        args.push(self.or()?);
                    }
                    if !self.eat(")") {
                        return Err(format!("missing `)` after the arguments of {n}"));
                    }
                    return call(&n, &args);
                }
                if n == "PI" {
                    return Ok(std::f64::consts::PI);
                }
                if let Some(v) = n.strip_prefix("v_") {
                    let t = self.vars.value(v, self.depth)?;
                    return self.vars.eval(&t, self.depth + 1);
                }
                Err(format!(
                    "`{n}` is not a number, a v_ variable or PI (thermo keywords, computes and fixes are run-time values)"
                ))
            }
            Some(t) => Err(format!("unexpected `{}`", t.text())),
            None => Err("the formula ends too early".into()),
        }
    }
}

fn call(name: &str, a: &[f64]) -> Result<f64, String> {
    let one = |f: fn(f64) -> f64| if a.len() == 1 { Ok(f(a[0])) } else { Err(format!("{name}() takes 1 argument")) };
    let two = |f: fn(f64, f64) -> f64| {
        if a.len() == 2 { Ok(f(a[0], a[1])) } else { Err(format!("{name}() takes 2 arguments")) }
    };
    match name {
        "sqrt" => one(f64::sqrt),
        "exp" => one(f64::exp),
        "ln" => one(f64::ln),
        "log" => one(f64::log10),
        "abs" => one(f64::abs),
        "sin" => one(f64::sin),
        "cos" => one(f64::cos),
        "tan" => one(f64::tan),
        "asin" => one(f64::asin),
        "acos" => one(f64::acos),
        "atan" => one(f64::atan),
        "floor" => one(f64::floor),
        "ceil" => one(f64::ceil),
        "round" => one(f64::round),
        "atan2" => two(f64::atan2),
        "min" => two(f64::min),
        "max" => two(f64::max),
        _ => Err(format!("function `{name}()` is not translated")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substitution_and_arithmetic_follow_lammps() {
        let mut v = Vars::default();
        for (n, s, x) in [
            ("R", "equal", "0.5"),
            ("a", "equal", "$R/5"),
            ("L", "equal", "v_R*3"),
            ("T", "index", "300."),
            ("mass", "equal", "0.1*0.1*0.1*1"),
        ] {
            // Definitions are substituted when read, as LAMMPS does.
            let text = v.substitute(x).unwrap();
            v.map.insert(n.into(), (s.into(), text));
        }
        assert_eq!(
            v.substitute("region box block -$L $L 0 ${a} units box").unwrap(),
            "region box block -1.5 1.5 0 0.1 units box"
        );
        assert_eq!(v.substitute("x $(2^3 - 1) ${T}").unwrap(), "x 7 300.");
        assert_eq!(v.eval("-2^2", 0).unwrap(), -4.0);
        assert_eq!(v.eval("2^-1", 0).unwrap(), 0.5);
        assert_eq!(v.eval("sqrt(16)+min(1,2)*(3>2)", 0).unwrap(), 5.0);
        assert_eq!(v.eval("round(0.6*10^3)", 0).unwrap(), 600.0);
        assert_eq!(v.substitute("${mass}").unwrap(), "0.001");
        assert_eq!(fmt_num(1.3806504e-8), "1.3806504e-08");
        assert_eq!(fmt_num(2.0 / 3.0), "0.666666666666667");
        assert_eq!(fmt_num(-12.5), "-12.5");
        assert!(v.eval("c_thermo_temp*2", 0).unwrap_err().contains("c_thermo_temp"));
        assert!(v.substitute("x ${nope}").unwrap_err().contains("nope"));
        v.map.insert("loop".into(), ("equal".into(), "v_loop+1".into()));
        assert!(v.eval("v_loop", 0).unwrap_err().contains("loop"));
    }
}
