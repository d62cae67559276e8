//! The macro's arguments: `key = value` pairs, each checked where it is written.

use proc_macro2::{Span, TokenStream};
use syn::ext::IdentExt;
use syn::parse::{Parse, ParseStream, Parser};
use syn::punctuated::Punctuated;
use syn::{Expr, ExprLit, Ident, Lit, LitStr, Token};

use qpgen::{Method, Options, Scalar};

/// The option names, in the order the documentation lists them.
pub(crate) const KEYS: &[&str] = &[
    "path",
    "scalar",
    "method",
    "module",
    "max_iterations",
    "safe_point",
];

/// The parsed arguments of one `projector!` call.
pub(crate) struct Args {
    /// The polytope file, as written.
    pub path: LitStr,
    /// `scalar = f32`, with the span of the value.
    pub scalar: Option<(Scalar, Span)>,
    /// `method = "active-set"`.
    pub method: Option<Method>,
    /// `module = name`.
    pub module: Option<Ident>,
    /// `max_iterations = 200`.
    pub max_iterations: Option<u32>,
    /// `safe_point = [0.0, 0.0]`, with the span of the value.
    pub safe_point: Option<(Vec<f64>, Span)>,
}

impl Args {
    /// The generator options, exactly as the CLI builds them from the same flags.
    pub fn options(&self) -> Options {
        let mut options = Options::default();
        if let Some((scalar, _)) = self.scalar {
            options = options.scalar(scalar);
        }
        if let Some(method) = self.method {
            options = options.method(method);
        }
        if let Some(module) = &self.module {
            options = options.module_name(module.to_string());
        }
        if let Some(limit) = self.max_iterations {
            options = options.max_iterations(limit);
        }
        if let Some((point, _)) = &self.safe_point {
            options = options.safe_point(point.clone());
        }
        options
    }
}

/// One `key = value` pair. The value is any expression, so that a wrong kind of value gets a
/// message about that value rather than a bare parse error.
struct Arg {
    key: Ident,
    value: Expr,
}

impl Parse for Arg {
    fn parse(input: ParseStream<'_>) -> syn::Result<Self> {
        let key = input.call(Ident::parse_any)?;
        input.parse::<Token![=]>()?;
        let value = input.parse()?;
        Ok(Arg { key, value })
    }
}

/// Collects errors so that one call reports all of them.
#[derive(Default)]
struct Errors(Option<syn::Error>);

impl Errors {
    fn push(&mut self, error: syn::Error) {
        match &mut self.0 {
            Some(first) => first.combine(error),
            None => self.0 = Some(error),
        }
    }

    fn at(&mut self, span: Span, message: impl std::fmt::Display) {
        self.push(syn::Error::new(span, message));
    }
}

/// Parses the macro input.
///
/// # Errors
/// Every problem with the arguments, combined: syntax, unknown or repeated options, values of
/// the wrong kind, and a missing `path`.
pub(crate) fn parse(input: TokenStream) -> syn::Result<Args> {
    // A missing `path` is reported on the arguments given, or on the call if there are none.
    let all = input.clone();
    let pairs = Punctuated::<Arg, Token![,]>::parse_terminated.parse2(input)?;
    let mut errors = Errors::default();
    let mut seen: Vec<Ident> = Vec::new();
    let mut path = None;
    let mut scalar = None;
    let mut method = None;
    let mut module = None;
    let mut max_iterations = None;
    let mut safe_point = None;
    for Arg { key, value } in pairs {
        let name = key.unraw().to_string();
        if !KEYS.contains(&name.as_str()) {
            errors.at(
                key.span(),
                format_args!(
                    "unknown option `{name}`; the options are {}",
                    KEYS.iter()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            );
            continue;
        }
        if seen.iter().any(|k| k.unraw() == name) {
            errors.at(key.span(), format_args!("duplicate option `{name}`"));
            continue;
        }
        seen.push(key);
        let result = match name.as_str() {
            "path" => string_literal(&value, "path = \"polytopes/hull28.json\"")
                .map(|lit| path = Some(lit)),
            "scalar" => parse_scalar(&value).map(|s| scalar = Some((s, span_of(&value)))),
            "method" => parse_method(&value).map(|m| method = Some(m)),
            "module" => parse_module(&value).map(|m| module = Some(m)),
            "safe_point" => parse_point(&value).map(|p| safe_point = Some((p, span_of(&value)))),
            _ => parse_limit(&value).map(|n| max_iterations = Some(n)),
        };
        if let Err(e) = result {
            errors.push(e);
        }
    }
    if !seen.iter().any(|k| k.unraw() == "path") {
        let message = "missing option `path`: the polytope file, e.g. `path = \"polytopes/hull28.json\"` (relative to the crate's Cargo.toml)";
        if all.is_empty() {
            errors.at(Span::call_site(), message);
        } else {
            errors.push(syn::Error::new_spanned(all, message));
        }
    }
    match (errors.0, path) {
        (Some(e), _) => Err(e),
        (None, Some(path)) => Ok(Args {
            path,
            scalar,
            method,
            module,
            max_iterations,
            safe_point,
        }),
        // A `path` that was seen but rejected has already given an error.
        (None, None) => Err(syn::Error::new(Span::call_site(), "missing option `path`")),
    }
}

fn span_of(value: &Expr) -> Span {
    syn::spanned::Spanned::span(value)
}

/// A string literal, or an error saying that only a literal works here.
fn string_literal(value: &Expr, example: &str) -> syn::Result<LitStr> {
    match value {
        Expr::Lit(ExprLit {
            lit: Lit::Str(lit), ..
        }) => Ok(lit.clone()),
        _ => Err(syn::Error::new_spanned(
            value,
            format!(
                "expected a string literal, e.g. `{example}`; macros and constants are not expanded here"
            ),
        )),
    }
}

/// A bare identifier such as `f32` or `hull28`.
fn identifier(value: &Expr) -> Option<&Ident> {
    match value {
        Expr::Path(p) if p.attrs.is_empty() && p.qself.is_none() => p.path.get_ident(),
        _ => None,
    }
}

fn parse_scalar(value: &Expr) -> syn::Result<Scalar> {
    let found = match identifier(value) {
        Some(ident) => match Scalar::from_name(&ident.to_string()) {
            Some(scalar) => return Ok(scalar),
            None => format!("`{ident}`"),
        },
        None => "this".to_string(),
    };
    Err(syn::Error::new_spanned(
        value,
        format!("unknown scalar type {found}: expected `f32` or `f64`, e.g. `scalar = f32`"),
    ))
}

fn parse_method(value: &Expr) -> syn::Result<Method> {
    let lit = string_literal(value, "method = \"active-set\"")?;
    Method::from_name(&lit.value()).ok_or_else(|| {
        syn::Error::new(
            lit.span(),
            format!(
                "unknown method {:?}: expected {:?}, {:?} or {:?}",
                lit.value(),
                Method::ActiveSet.name(),
                Method::Explicit.name(),
                Method::InteriorPoint.name()
            ),
        )
    })
}

fn parse_module(value: &Expr) -> syn::Result<Ident> {
    match identifier(value) {
        Some(ident) if !ident.to_string().starts_with("r#") && ident.to_string().is_ascii() => {
            Ok(ident.clone())
        }
        _ => Err(syn::Error::new_spanned(
            value,
            "expected the module name as a plain ASCII identifier, e.g. `module = hull28_f32`",
        )),
    }
}

fn parse_limit(value: &Expr) -> syn::Result<u32> {
    match value {
        Expr::Lit(ExprLit {
            lit: Lit::Int(lit), ..
        }) => lit.base10_parse::<u32>(),
        _ => Err(syn::Error::new_spanned(
            value,
            "expected an integer literal, e.g. `max_iterations = 200`",
        )),
    }
}

/// An array of number literals, each optionally negated: `[0, -1.5, 2e-3]`.
fn parse_point(value: &Expr) -> syn::Result<Vec<f64>> {
    let error = || {
        syn::Error::new_spanned(
            value,
            "expected an array of number literals, e.g. `safe_point = [0.0, -1.5, 2.0]`",
        )
    };
    let Expr::Array(array) = value else {
        return Err(error());
    };
    array
        .elems
        .iter()
        .map(|e| {
            let (negative, e) = match e {
                Expr::Unary(u) if matches!(u.op, syn::UnOp::Neg(_)) => (true, &*u.expr),
                e => (false, e),
            };
            let v = match e {
                Expr::Lit(ExprLit {
                    lit: Lit::Float(lit),
                    ..
                }) => lit.base10_parse::<f64>()?,
                Expr::Lit(ExprLit {
                    lit: Lit::Int(lit), ..
                }) => lit.base10_parse::<f64>()?,
                _ => return Err(error()),
            };
            Ok(if negative { -v } else { v })
        })
        .collect()
}
