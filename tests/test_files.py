"""The one reader of input files: every way a file can be unreadable is one line naming it."""

import pytest

from gyrodesign import files
from gyrodesign.errors import ParameterError
from gyrodesign.files import read_json, read_toml


def refused(path, reader=read_toml):
    with pytest.raises(ParameterError) as info:
        reader(path, "problem")
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"problem '{path}': "), message
    return message


def test_missing_file(tmp_path):
    assert refused(tmp_path / "none.toml").endswith("no such file")


def test_directory(tmp_path):
    assert refused(tmp_path).endswith("is a directory, not a file")


def test_permission_denied(tmp_path, monkeypatch):
    """(Faked: the tests may run as root, who reads any file.)"""
    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(files, "open", denied, raising=False)
    assert refused(tmp_path / "secret.toml").endswith("permission denied")


@pytest.mark.parametrize("content, byte", [
    ("a = 'é'\n".encode("latin-1"), "0xe9"),
    ("a = 1\n".encode("utf-16"), "0xff"),
    (bytes(range(128, 256)), "0x80"),
])
def test_not_utf8(tmp_path, content, byte):
    path = tmp_path / "f.toml"
    path.write_bytes(content)
    assert f"not UTF-8 text (byte {byte} at offset" in refused(path)


def test_utf8_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "f.json"
    path.write_bytes(b"\xef\xbb\xbf[1, 2]")
    assert read_json(path, "schedule") == [1, 2]


@pytest.mark.parametrize("reader, text", [(read_json, "[" * 100000),
                                          (read_toml, "a = " + "{b = " * 100000)])
def test_nested_too_deeply(tmp_path, reader, text):
    path = tmp_path / "deep"
    path.write_text(text)
    assert refused(path, reader).endswith("nested too deeply")


@pytest.mark.parametrize("reader, text", [(read_json, "[" + "9" * 5000 + "]"),
                                          (read_toml, "a = " + "9" * 5000)])
def test_number_too_long_to_convert(tmp_path, reader, text):
    """Python refuses to convert integers of more than 4300 digits (a ValueError that is not a
    decode error): still one line."""
    path = tmp_path / "long"
    path.write_text(text)
    assert "not valid" in refused(path, reader)


def test_malformed(tmp_path):
    path = tmp_path / "f.json"
    path.write_text("{")
    assert "not valid JSON" in refused(path, read_json)


def test_message_with_control_characters_stays_one_line(tmp_path):
    """A file name (or any text from a file) cannot split the line or reach the terminal."""
    with pytest.raises(ParameterError) as info:
        read_toml(tmp_path / "a\nb\x1b[2J.toml", "problem")
    message = str(info.value)
    assert "\n" not in message and "\x1b" not in message
    assert "a\\nb\\x1b[2J.toml': no such file" in message


@pytest.mark.parametrize("name", ["a\x00b.toml", "x" * 5000])
def test_names_no_file_can_have(tmp_path, name):
    """A NUL byte (ValueError) or a name longer than the system allows (OSError)."""
    message = str(pytest.raises(ParameterError, read_toml, name, "problem").value)
    assert message.endswith(("not a valid file name", "cannot be read (File name too long)"))
    assert not files.is_file(name)
