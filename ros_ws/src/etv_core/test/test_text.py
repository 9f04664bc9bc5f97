from etv_core.text import plain


def test_plain_removes_rest_markup():
    doc = "Uses :mod:`etv_plant.faults` and :func:`min_move_time`, ``-p x:=1`` or :class:`A`."
    assert plain(doc) == "Uses etv_plant.faults and min_move_time(), -p x:=1 or A."


def test_plain_keeps_text_without_markup():
    assert plain("a `b` c") == "a `b` c"
    assert plain(None) == ""
