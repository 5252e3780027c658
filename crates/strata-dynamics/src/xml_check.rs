//! The well-formedness of a URDF file's XML, checked before the URDF is read: any fault
//! anywhere in the file (also inside elements the URDF reader ignores) is reported with
//! its line and column, which the URDF reader's own errors do not give.

use xml::common::Position;
use xml::reader::{ParserConfig, XmlEvent};

/// A fault in the XML: where (1-based line and column) and what.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct XmlFault {
    /// Line, counting from 1.
    pub line: u64,
    /// Column, counting from 1.
    pub column: u64,
    /// What is wrong.
    pub message: String,
}

/// Reads `xml` through a strict XML parser (one root element, matching tags, quoted and
/// unique attributes, defined entities, valid characters) and returns the first fault.
pub(crate) fn check_well_formed(xml: &str) -> Result<(), XmlFault> {
    let config = ParserConfig::new()
        .allow_multiple_root_elements(false)
        .ignore_comments(true)
        .trim_whitespace(false);
    let mut reader = config.create_reader(xml.as_bytes());
    loop {
        match reader.next() {
            Ok(XmlEvent::EndDocument) => return Ok(()),
            Ok(_) => {}
            Err(e) => {
                let p = e.position();
                return Err(XmlFault {
                    line: p.row + 1,
                    column: p.column + 1,
                    message: e.msg().to_owned(),
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fault(xml: &str) -> XmlFault {
        check_well_formed(xml).unwrap_err()
    }

    #[test]
    fn well_formed_files_pass() {
        check_well_formed(
            "<?xml version=\"1.0\"?>\n<!-- c -->\n<robot name=\"r\"><a b='1'/></robot>\n",
        )
        .unwrap();
    }

    #[test]
    fn faults_have_line_and_column() {
        let f = fault("<robot>\n  <link>\n  </joint>\n</robot>");
        assert_eq!(f.line, 3, "{f:?}");
        let f = fault("<robot>\n<link name=\"a\" name=\"b\"/>\n</robot>");
        assert_eq!(f.line, 2, "{f:?}");
        let f = fault("<robot>\n<link name=a/>\n</robot>");
        assert_eq!(f.line, 2, "{f:?}");
        let f = fault("<robot/>\n<robot/>");
        assert_eq!(f.line, 2, "{f:?}");
        let f = fault("<robot>\n<visual>&nbsp;</visual>\n</robot>");
        assert_eq!(f.line, 2, "{f:?}");
        let f = fault("<robot>\n<link>");
        assert_eq!(f.line, 2, "{f:?}");
    }
}
