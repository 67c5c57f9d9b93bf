//! `#[derive(Keys)]` and `#[derive(Choice)]` for the case structs of `lhmm`: each key's
//! type, default, allowed range and doc are read from the field itself (its type, its
//! `#[serde(default ...)]`, its `#[key(range = "...", note = "...")]` and its doc comment),
//! so the key reference, the raw-table check and the range validation have one source.
//!
//! The generated code names `crate::keys`, so the derives are for the `lhmm` crate only.

use proc_macro::TokenStream;
use proc_macro2::TokenStream as Tokens;
use quote::quote;
use syn::{parse_macro_input, Attribute, Data, DeriveInput, Expr, Fields, Lit, Meta, Type};

/// A table of the case file: `impl crate::keys::Keys`.
#[proc_macro_derive(Keys, attributes(key))]
pub fn derive_keys(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    match keys(&input) {
        Ok(t) => t.into(),
        Err(e) => e.to_compile_error().into(),
    }
}

/// A name of a fixed set (a unit-variant enum): `impl crate::keys::Leaf`, `NAMES`, `name()`.
#[proc_macro_derive(Choice)]
pub fn derive_choice(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    match choice(&input) {
        Ok(t) => t.into(),
        Err(e) => e.to_compile_error().into(),
    }
}

/// How serde fills a missing field.
enum SerdeDefault {
    None,
    Trait,
    Path(syn::Path),
}

/// What the attributes of one field say.
struct FieldAttrs {
    doc: String,
    rename: Option<String>,
    default: SerdeDefault,
    section: bool,
    tables: bool,
    range: Option<String>,
    note: Option<String>,
}

fn doc_of(attrs: &[Attribute]) -> String {
    let lines: Vec<String> = attrs
        .iter()
        .filter(|a| a.path().is_ident("doc"))
        .filter_map(|a| match &a.meta {
            Meta::NameValue(nv) => match &nv.value {
                Expr::Lit(l) => match &l.lit {
                    Lit::Str(s) => Some(s.value().trim().to_string()),
                    _ => None,
                },
                _ => None,
            },
            _ => None,
        })
        .collect();
    lines.join(" ").trim().to_string()
}

/// `#[serde(...)]` items this derive reads: rename, default, rename_all.
fn serde_items(
    attrs: &[Attribute],
    mut f: impl FnMut(&syn::meta::ParseNestedMeta) -> syn::Result<()>,
) -> syn::Result<()> {
    for a in attrs.iter().filter(|a| a.path().is_ident("serde")) {
        a.parse_nested_meta(|m| {
            f(&m)?;
            // skip values of items we do not read
            if m.input.peek(syn::Token![=]) {
                let _: Expr = m.value()?.parse()?;
            }
            Ok(())
        })?;
    }
    Ok(())
}

fn field_attrs(attrs: &[Attribute]) -> syn::Result<FieldAttrs> {
    let mut out = FieldAttrs {
        doc: doc_of(attrs),
        rename: None,
        default: SerdeDefault::None,
        section: false,
        tables: false,
        range: None,
        note: None,
    };
    serde_items(attrs, |m| {
        if m.path.is_ident("rename") {
            let s: syn::LitStr = m.value()?.parse()?;
            out.rename = Some(s.value());
        } else if m.path.is_ident("default") {
            if m.input.peek(syn::Token![=]) {
                let s: syn::LitStr = m.value()?.parse()?;
                out.default = SerdeDefault::Path(s.parse()?);
            } else {
                out.default = SerdeDefault::Trait;
            }
        }
        Ok(())
    })?;
    for a in attrs.iter().filter(|a| a.path().is_ident("key")) {
        a.parse_nested_meta(|m| {
            if m.path.is_ident("section") {
                out.section = true;
            } else if m.path.is_ident("tables") {
                out.tables = true;
            } else if m.path.is_ident("range") {
                let s: syn::LitStr = m.value()?.parse()?;
                out.range = Some(s.value());
            } else if m.path.is_ident("note") {
                let s: syn::LitStr = m.value()?.parse()?;
                out.note = Some(s.value());
            } else {
                return Err(m.error("expected section, tables, range = \"..\" or note = \"..\""));
            }
            Ok(())
        })?;
    }
    Ok(out)
}

/// `T` of `Option<T>` / `Vec<T>` (by the last path segment's name).
fn inner<'a>(ty: &'a Type, wrapper: &str) -> Option<&'a Type> {
    let Type::Path(p) = ty else { return None };
    let seg = p.path.segments.last()?;
    if seg.ident != wrapper {
        return None;
    }
    match &seg.arguments {
        syn::PathArguments::AngleBracketed(a) => match a.args.first()? {
            syn::GenericArgument::Type(t) => Some(t),
            _ => None,
        },
        _ => None,
    }
}

/// One end of a range: the bound and whether it is excluded.
type End = Option<(f64, bool)>;

/// A range as written (`> 0`, `>= 1`, `< 1`, `(0, 1]`, `[0, 1]`, `1 to 12`) as
/// `crate::keys::Bounds`.
fn bounds(text: &str, span: proc_macro2::Span) -> syn::Result<Tokens> {
    let num = |s: &str| -> syn::Result<f64> {
        s.trim()
            .parse::<f64>()
            .map_err(|_| syn::Error::new(span, format!("range {text:?}: {s:?} is not a number")))
    };
    let t = text.trim();
    let (lo, hi): (End, End) = if let Some(r) = t.strip_prefix(">=") {
        (Some((num(r)?, false)), None)
    } else if let Some(r) = t.strip_prefix('>') {
        (Some((num(r)?, true)), None)
    } else if let Some(r) = t.strip_prefix("<=") {
        (None, Some((num(r)?, false)))
    } else if let Some(r) = t.strip_prefix('<') {
        (None, Some((num(r)?, true)))
    } else if let Some((a, b)) = t.split_once(" to ") {
        (Some((num(a)?, false)), Some((num(b)?, false)))
    } else if (t.starts_with('(') || t.starts_with('[')) && (t.ends_with(')') || t.ends_with(']')) {
        let (a, b) = t[1..t.len() - 1]
            .split_once(',')
            .ok_or_else(|| syn::Error::new(span, format!("range {text:?}: expected (a, b]")))?;
        (
            Some((num(a)?, t.starts_with('('))),
            Some((num(b)?, t.ends_with(')'))),
        )
    } else {
        return Err(syn::Error::new(
            span,
            format!("range {text:?}: expected > a, >= a, < b, <= b, (a, b], [a, b] or a to b"),
        ));
    };
    let opt = |b: End| match b {
        Some((v, open)) => quote! { ::core::option::Option::Some((#v, #open)) },
        None => quote! { ::core::option::Option::None },
    };
    let (lo, hi) = (opt(lo), opt(hi));
    Ok(quote! { crate::keys::Bounds { lo: #lo, hi: #hi, text: #t } })
}

fn keys(input: &DeriveInput) -> syn::Result<Tokens> {
    let name = &input.ident;
    let Data::Struct(data) = &input.data else {
        return Err(syn::Error::new_spanned(
            input,
            "Keys is for structs; use Choice for enums",
        ));
    };
    let Fields::Named(fields) = &data.fields else {
        return Err(syn::Error::new_spanned(input, "Keys needs named fields"));
    };
    let mut container_default = false;
    serde_items(&input.attrs, |m| {
        if m.path.is_ident("default") && !m.input.peek(syn::Token![=]) {
            container_default = true;
        }
        Ok(())
    })?;
    let mut describe = Vec::new();
    let mut check = Vec::new();
    for f in &fields.named {
        let ident = f.ident.as_ref().expect("named field");
        let a = field_attrs(&f.attrs)?;
        let key = a.rename.clone().unwrap_or_else(|| ident.to_string());
        let doc = &a.doc;
        let ty = &f.ty;
        let option = inner(ty, "Option");
        let defaulted = !matches!(a.default, SerdeDefault::None) || container_default;
        let required = !defaulted && option.is_none();
        if a.section || a.tables {
            let (table, array) = if a.tables {
                (
                    inner(ty, "Vec")
                        .ok_or_else(|| syn::Error::new_spanned(ty, "tables needs Vec<T>"))?,
                    true,
                )
            } else {
                (option.unwrap_or(ty), false)
            };
            let p = if array {
                quote! { format!("{}[]", crate::keys::join(path, #key)) }
            } else {
                quote! { crate::keys::join(path, #key) }
            };
            describe.push(quote! {
                let p = #p;
                out.section(&p, #doc, #required, #array);
                <#table as crate::keys::Keys>::describe(&p, out);
            });
            check.push(if array {
                quote! { for (i, v) in self.#ident.iter().enumerate() {
                    crate::keys::Keys::check(v, &format!("{}[{i}]", crate::keys::join(path, #key)))?;
                } }
            } else if option.is_some() {
                quote! { if let ::core::option::Option::Some(v) = &self.#ident {
                    crate::keys::Keys::check(v, &crate::keys::join(path, #key))?;
                } }
            } else {
                quote! { crate::keys::Keys::check(&self.#ident, &crate::keys::join(path, #key))?; }
            });
            continue;
        }
        let default = match &a.default {
            SerdeDefault::Path(p) => quote! { crate::keys::toml_text(&#p()) },
            SerdeDefault::Trait => {
                quote! { crate::keys::toml_text(&<#ty as ::core::default::Default>::default()) }
            }
            SerdeDefault::None if container_default => {
                quote! { crate::keys::toml_text(&<Self as ::core::default::Default>::default().#ident) }
            }
            SerdeDefault::None => quote! { ::core::option::Option::None },
        };
        let b = match &a.range {
            Some(r) => bounds(r, ident.span())?,
            None => quote! { crate::keys::Bounds::NONE },
        };
        let note = match &a.note {
            Some(n) => quote! { ::core::option::Option::Some(#n) },
            None => quote! { ::core::option::Option::None },
        };
        describe.push(quote! {
            out.key(crate::keys::KeyDoc {
                path: crate::keys::join(path, #key),
                ty: <#ty as crate::keys::Leaf>::TYPE,
                default: #default,
                required: #required,
                allowed: crate::keys::allowed(<#ty as crate::keys::Leaf>::TYPE, &#b, #note),
                range: #b,
                doc: #doc,
            });
        });
        check.push(quote! {
            crate::keys::Leaf::check(&self.#ident, &crate::keys::join(path, #key), &#b)?;
        });
    }
    Ok(quote! {
        impl crate::keys::Keys for #name {
            fn describe(path: &str, out: &mut crate::keys::Schema) {
                #(#describe)*
            }
            fn check(&self, path: &str) -> crate::Result<()> {
                #(#check)*
                ::core::result::Result::Ok(())
            }
        }
    })
}

/// `CamelCase` as serde's `rename_all = "snake_case"` writes it.
fn snake(s: &str) -> String {
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if c.is_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.extend(c.to_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

fn choice(input: &DeriveInput) -> syn::Result<Tokens> {
    let name = &input.ident;
    let Data::Enum(data) = &input.data else {
        return Err(syn::Error::new_spanned(
            input,
            "Choice is for enums of unit variants",
        ));
    };
    let mut rename_all = None;
    serde_items(&input.attrs, |m| {
        if m.path.is_ident("rename_all") {
            let s: syn::LitStr = m.value()?.parse()?;
            rename_all = Some(s.value());
        }
        Ok(())
    })?;
    let mut names = Vec::new();
    let mut arms = Vec::new();
    for v in &data.variants {
        if !matches!(v.fields, Fields::Unit) {
            return Err(syn::Error::new_spanned(v, "Choice needs unit variants"));
        }
        let mut text = match rename_all.as_deref() {
            Some("snake_case") => snake(&v.ident.to_string()),
            Some("lowercase") => v.ident.to_string().to_lowercase(),
            None => v.ident.to_string(),
            Some(other) => {
                return Err(syn::Error::new_spanned(
                    input,
                    format!("rename_all = {other:?} is not supported"),
                ))
            }
        };
        serde_items(&v.attrs, |m| {
            if m.path.is_ident("rename") {
                let s: syn::LitStr = m.value()?.parse()?;
                text = s.value();
            }
            Ok(())
        })?;
        let ident = &v.ident;
        arms.push(quote! { #name::#ident => #text });
        names.push(text);
    }
    Ok(quote! {
        impl #name {
            /// The names a case file may give, in declaration order.
            pub const NAMES: &'static [&'static str] = &[#(#names),*];
            /// The name a case file gives this value.
            pub fn name(self) -> &'static str {
                match self { #(#arms),* }
            }
        }
        impl crate::keys::Leaf for #name {
            const TYPE: crate::keys::KeyType = crate::keys::KeyType::Choice(#name::NAMES);
            fn check(&self, _: &str, _: &crate::keys::Bounds) -> crate::Result<()> {
                ::core::result::Result::Ok(())
            }
        }
    })
}
