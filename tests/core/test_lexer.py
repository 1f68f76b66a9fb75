from wfbridge.lexer import lex


def test_continuation_reports_first_line_and_token_positions():
    sts = list(lex("v 0 0 0\nf 1 2 \\\n  3 \\\n4\n"))
    assert [s.keyword for s in sts] == ["v", "f"]
    f = sts[1]
    assert f.line == 2
    assert f.args == ["1", "2", "3", "4"]
    assert [(t.line, t.col) for t in f.tokens] == [(2, 1), (2, 3), (2, 5), (3, 3), (4, 1)]


def test_backslash_glued_to_token():
    (st,) = list(lex("bmat u 1 2\\\n3 4\n"))
    assert st.args == ["u", "1", "2", "3", "4"]


def test_comments_whole_line_and_trailing():
    sts = list(lex("# head\nf 1 2 3 # note\nv 1#2 3\n"))
    assert sts[0].keyword == "" and sts[0].comment == " head"
    assert sts[1].args == ["1", "2", "3"] and sts[1].comment == " note"
    # '#' inside a token is not a comment (only at the start of a token)
    assert sts[2].args == ["1#2", "3"]


def test_crlf_tabs_blank_lines_and_no_final_newline():
    sts = list(lex("\r\n\tv\t1 2 3\r\n\r\nf 1 2 3"))
    assert [(s.keyword, s.line) for s in sts] == [("v", 2), ("f", 4)]
    assert sts[0].tokens[0].col == 2


def test_continuation_at_eof_is_flagged():
    (st,) = list(lex("f 1 2 3 \\"))
    assert st.continued_at_eof and st.args == ["1", "2", "3"]
