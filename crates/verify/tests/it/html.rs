//! The report page's HTML escaping.

use verify::html::esc;

#[test]
fn escapes_markup_and_quotes() {
    assert_eq!(
        esc(r#"<a href="x">'&'</a>"#),
        "&lt;a href=&quot;x&quot;&gt;&#39;&amp;&#39;&lt;/a&gt;"
    );
    assert_eq!(esc("plain-name_1"), "plain-name_1");
}
