"""The reports' Markdown as one HTML page (pure text in, text out)."""

from align_agent.html_page import markdown_to_html, write_page


def test_tables_images_lists_and_code_render():
    md = (
        "# Title\n\nsome `k: v` text\nwrapped\n\n| a | b |\n|---|---|\n| 1 | 2 |\n| 3 | 4 |\n\n"
        "- one\n- two\n\n![fig](f.png)\n"
    )
    page = markdown_to_html(md, "T")
    assert "<title>T</title>" in page and "<h1>Title</h1>" in page
    assert "<p>some <code>k: v</code> text wrapped</p>" in page
    assert "<thead><tr><th>a</th><th>b</th></tr></thead>" in page
    assert page.count("<tr>") == 3 and "<td>3</td><td>4</td>" in page
    assert "<ul><li>one</li><li>two</li></ul>" in page
    assert '<img src="f.png" alt="fig">' in page


def test_text_is_escaped():
    page = markdown_to_html('| x |\n|---|\n| <script>alert("a")</script> |\n\n"&" <b>\n', "<t>")
    assert "<script>alert" not in page and "&lt;script&gt;" in page
    assert "&quot;&amp;&quot; &lt;b&gt;" in page and "<title>&lt;t&gt;</title>" in page


def test_a_pipe_line_without_a_rule_is_a_paragraph():
    assert "<table>" not in markdown_to_html("| not a table\nstill text\n", "t")


def test_write_page_writes_index_html(tmp_path):
    p = write_page(tmp_path, "# x\n", "t")
    assert p == tmp_path / "index.html" and "<h1>x</h1>" in p.read_text()
