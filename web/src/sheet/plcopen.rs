//! PLCopen TC6 XML 2.01 export (issue #13): the same function blocks as the
//! Structured Text export ([`super::st::blocks`]), each a `pou` of type
//! `functionBlock` with its declarations as `inputVars` / `outputVars` /
//! `localVars` (`constant="true"` for the tuned parameters) / `tempVars` and
//! its ST body, the interchange format CODESYS, TwinCAT and Beremiz import.
//! Rendered by the askama template `templates/plcopen.xml` (text escaped);
//! the tests validate it against the TC6 XSD with xmllint and compile the
//! bodies with matiec (docs/sheet.md).

use askama::Template;

use super::Sheet;
use super::st::{self, ExportOptions, Init, Precision, Section, Ty, Var};

/// The PLCopen namespace of TC6 XML 2.01.
pub const NAMESPACE: &str = "http://www.plcopen.org/xml/tc6_0201";

#[derive(Template)]
#[template(path = "plcopen.xml")]
struct Project {
    version: String,
    created: String,
    project: String,
    comment: String,
    pous: Vec<Pou>,
}

struct Pou {
    name: &'static str,
    doc: String,
    lists: Vec<VarList>,
    body: String,
}

struct VarList {
    tag: &'static str,
    constant: bool,
    vars: Vec<XmlVar>,
}

struct XmlVar {
    name: &'static str,
    /// Markup of the type (element names only, nothing user-supplied).
    type_xml: String,
    /// Markup of the initial value (numeric literals only), empty if none.
    init_xml: String,
    doc: String,
}

/// The sheet's function blocks as a PLCopen TC6 XML 2.01 project.
pub fn to_plcopen_xml(s: &Sheet, o: ExportOptions) -> String {
    let project = Project {
        version: env!("CARGO_PKG_VERSION").into(),
        created: xsd_date_time(&s.provenance.date_utc),
        project: format!("hydrotune {}", st::ascii_text(&s.axis_name, 80)),
        comment: st::file_header(s, o),
        pous: st::blocks(s, o).iter().map(pou).collect(),
    };
    // Rendering plain strings cannot fail; keep the error visible if it does.
    project
        .render()
        .unwrap_or_else(|e| format!("<!-- render error: {e} -->"))
}

fn pou(b: &st::Block) -> Pou {
    Pou {
        name: b.name,
        doc: b.doc.clone(),
        lists: b
            .sections
            .iter()
            .map(|(section, vars)| VarList {
                tag: tag(*section),
                constant: *section == Section::Constant,
                vars: vars.iter().map(|v| xml_var(v, b.precision)).collect(),
            })
            .collect(),
        body: b.body.clone(),
    }
}

fn tag(s: Section) -> &'static str {
    match s {
        Section::Input => "inputVars",
        Section::Output => "outputVars",
        Section::State | Section::Constant => "localVars",
        Section::Temp => "tempVars",
    }
}

fn xml_var(v: &Var, p: Precision) -> XmlVar {
    XmlVar {
        name: v.name,
        type_xml: type_xml(&v.ty, p),
        init_xml: v.init.as_ref().map(|i| init_xml(i, p)).unwrap_or_default(),
        doc: v.doc.clone(),
    }
}

fn type_xml(t: &Ty, p: Precision) -> String {
    match t {
        Ty::FloatArray(n) => format!(
            "<array><dimension lower=\"0\" upper=\"{}\"/><baseType><{}/></baseType></array>",
            n - 1,
            p.type_name()
        ),
        Ty::Fb(name) => format!("<derived name=\"{name}\"/>"),
        other => format!("<{}/>", st::type_text(other, p)),
    }
}

fn init_xml(i: &Init, p: Precision) -> String {
    match i {
        Init::FloatArray(vs) => {
            let items: String = vs
                .iter()
                .map(|v| format!("<value><simpleValue value=\"{}\"/></value>", p.lit(*v)))
                .collect();
            format!("<arrayValue>{items}</arrayValue>")
        }
        other => format!("<simpleValue value=\"{}\"/>", st::init_text(other, p)),
    }
}

/// `YYYY-MM-DDThh:mm:ss[Z]` as the schema's xsd:dateTime wants it; anything
/// else (e.g. a hand-made date) becomes the Unix epoch rather than an
/// invalid document.
fn xsd_date_time(s: &str) -> String {
    let b = s.as_bytes();
    let digits =
        |r: std::ops::Range<usize>| r.clone().all(|i| b.get(i).is_some_and(u8::is_ascii_digit));
    let shape = b.len() >= 19
        && digits(0..4)
        && b[4] == b'-'
        && digits(5..7)
        && b[7] == b'-'
        && digits(8..10)
        && b[10] == b'T'
        && digits(11..13)
        && b[13] == b':'
        && digits(14..16)
        && b[16] == b':'
        && digits(17..19);
    if shape {
        let tz = if s.ends_with('Z') { "Z" } else { "" };
        format!("{}{tz}", &s[..19])
    } else {
        "1970-01-01T00:00:00Z".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_become_xsd_date_times() {
        assert_eq!(
            xsd_date_time("2026-12-17T04:30:00Z"),
            "2026-12-17T04:30:00Z"
        );
        assert_eq!(
            xsd_date_time("2026-12-17T04:30:00.123Z"),
            "2026-12-17T04:30:00Z"
        );
        assert_eq!(
            xsd_date_time("2026-12-17T04:30:00+01:00"),
            "2026-12-17T04:30:00"
        );
        assert_eq!(xsd_date_time("test"), "1970-01-01T00:00:00Z");
        assert_eq!(xsd_date_time("2026-12-17"), "1970-01-01T00:00:00Z");
    }
}
