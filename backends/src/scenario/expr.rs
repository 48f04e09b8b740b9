//! Numbers in scenario files: a TOML number, or a string holding an
//! arithmetic expression over numbers, `pi` and `deg` (= π/180), with
//! `+ − * /` and parentheses: `"0.95*pi"`, `"pi - 1"`, `"76*deg"`.

/// What is wrong with an expression.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub(crate) enum ExprError {
    /// Text left over after a whole expression.
    #[error("unexpected `{rest}` in \"{src}\"")]
    Trailing { rest: String, src: String },
    /// A character no expression may hold here.
    #[error("unexpected `{0}`")]
    Unexpected(char),
    /// An opening parenthesis not closed.
    #[error("missing `)`")]
    MissingParenthesis,
    /// A name other than `pi` and `deg`.
    #[error("unknown name `{0}` (known: pi, deg)")]
    UnknownName(String),
    /// Digits that do not form a number (`1..2`).
    #[error("`{0}` is not a number")]
    NotANumber(String),
    /// An operator with nothing after it.
    #[error("the expression ends too early")]
    EndsEarly,
}

/// Evaluates an expression; `Err` says what is wrong with it.
pub(crate) fn eval(src: &str) -> Result<f64, ExprError> {
    let mut p = Parser {
        s: src.as_bytes(),
        i: 0,
    };
    let v = p.expr()?;
    p.skip_ws();
    if p.i != p.s.len() {
        return Err(ExprError::Trailing {
            rest: src[p.i..].to_string(),
            src: src.to_string(),
        });
    }
    Ok(v)
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn skip_ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.skip_ws();
        self.s.get(self.i).copied()
    }

    fn expr(&mut self) -> Result<f64, ExprError> {
        let mut v = self.term()?;
        while let Some(c @ (b'+' | b'-')) = self.peek() {
            self.i += 1;
            let r = self.term()?;
            v = if c == b'+' { v + r } else { v - r };
        }
        Ok(v)
    }

    fn term(&mut self) -> Result<f64, ExprError> {
        let mut v = self.factor()?;
        while let Some(c @ (b'*' | b'/')) = self.peek() {
            self.i += 1;
            let r = self.factor()?;
            v = if c == b'*' { v * r } else { v / r };
        }
        Ok(v)
    }

    fn factor(&mut self) -> Result<f64, ExprError> {
        match self.peek() {
            Some(b'-') => {
                self.i += 1;
                Ok(-self.factor()?)
            }
            Some(b'+') => {
                self.i += 1;
                self.factor()
            }
            Some(b'(') => {
                self.i += 1;
                let v = self.expr()?;
                if self.peek() != Some(b')') {
                    return Err(ExprError::MissingParenthesis);
                }
                self.i += 1;
                Ok(v)
            }
            Some(c) if c.is_ascii_alphabetic() => {
                let start = self.i;
                while self.i < self.s.len() && self.s[self.i].is_ascii_alphabetic() {
                    self.i += 1;
                }
                match &self.s[start..self.i] {
                    b"pi" => Ok(std::f64::consts::PI),
                    b"deg" => Ok(std::f64::consts::PI / 180.0),
                    other => Err(ExprError::UnknownName(
                        String::from_utf8_lossy(other).into_owned(),
                    )),
                }
            }
            Some(c) if c.is_ascii_digit() || c == b'.' => {
                let start = self.i;
                while self.i < self.s.len()
                    && (self.s[self.i].is_ascii_digit() || matches!(self.s[self.i], b'.' | b'_'))
                {
                    self.i += 1;
                }
                // An exponent: 1e-3, 2.5E+4.
                if self.i < self.s.len() && matches!(self.s[self.i], b'e' | b'E') {
                    let save = self.i;
                    self.i += 1;
                    if self.i < self.s.len() && matches!(self.s[self.i], b'+' | b'-') {
                        self.i += 1;
                    }
                    let digits = self.i;
                    while self.i < self.s.len() && self.s[self.i].is_ascii_digit() {
                        self.i += 1;
                    }
                    if self.i == digits {
                        self.i = save;
                    }
                }
                let text = String::from_utf8_lossy(&self.s[start..self.i]).replace('_', "");
                text.parse::<f64>()
                    .map_err(|_| ExprError::NotANumber(text.clone()))
            }
            Some(c) => Err(ExprError::Unexpected(c as char)),
            None => Err(ExprError::EndsEarly),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::eval;
    use std::f64::consts::PI;

    #[test]
    fn expressions_of_pi_and_degrees() {
        assert_eq!(eval("0.95*pi").unwrap(), 0.95 * PI);
        assert_eq!(eval("pi - 1").unwrap(), PI - 1.0);
        assert_eq!(eval(" 2 * (pi + 1) / 4 ").unwrap(), 2.0 * (PI + 1.0) / 4.0);
        assert!((eval("180*deg").unwrap() - PI).abs() < 1e-15);
        assert_eq!(eval("-1.5e-3").unwrap(), -1.5e-3);
        assert_eq!(eval("1e3").unwrap(), 1000.0);
    }

    #[test]
    fn malformed_expressions_are_errors() {
        for bad in ["", "pie", "1 +", "(1", "2 ** 3", "1..2", "pi 1"] {
            assert!(eval(bad).is_err(), "{bad:?} should not parse");
        }
    }
}
