"""Who may use the browser tool (pure): the hosts of the address served, foreign hosts and origins, the token."""
import pytest

from swarm_ui.access import MIN_TOKEN_LENGTH, TOKEN_ENV, accepted_hosts, new_token, refusal, token_from, token_refusal

HOSTS = accepted_hosts("127.0.0.1", 8765)


def test_the_hosts_of_a_loopback_bind_are_its_loopback_names():
    assert HOSTS == {"127.0.0.1:8765", "localhost:8765", "[::1]:8765"}
    assert accepted_hosts("0.0.0.0", 8765) == HOSTS  # a wildcard names no host of its own
    assert accepted_hosts("192.168.1.5", 8765) == HOSTS | {"192.168.1.5:8765"}
    assert accepted_hosts("fd00::5", 8765) == HOSTS | {"[fd00::5]:8765"}
    assert "localhost" in accepted_hosts("127.0.0.1", 80)  # the default port may be left out


@pytest.mark.parametrize("headers", [
    {"Host": "127.0.0.1:8765"}, {"Host": "LocalHost:8765", "Origin": "http://localhost:8765"},
    {"Host": "[::1]:8765", "Origin": "http://127.0.0.1:8765"}])
def test_our_own_host_and_origin_pass(headers):
    assert refusal(headers, HOSTS) is None


@pytest.mark.parametrize("headers, reason", [
    ({}, "no Host header"),
    ({"Host": "evil.example:8765"}, "foreign Host 'evil.example:8765'"),
    ({"Host": "127.0.0.1:8766"}, "foreign Host '127.0.0.1:8766'"),
    ({"Host": "127.0.0.1"}, "foreign Host '127.0.0.1'"),
    ({"Host": "127.0.0.1:8765", "Origin": "http://evil.example"}, "foreign Origin 'http://evil.example'"),
    ({"Host": "127.0.0.1:8765", "Origin": "null"}, "foreign Origin 'null'"),
    ({"Host": "127.0.0.1:8765", "Origin": "https://127.0.0.1:8765"}, "foreign Origin 'https://127.0.0.1:8765'"),
    ({"Host": "127.0.0.1:8765", "Origin": "http://127.0.0.1:8765.evil.example"},
     "foreign Origin 'http://127.0.0.1:8765.evil.example'"),
    ({"Host": "x" * 200}, f"foreign Host {'x' * 80!r}..."),
])
def test_foreign_hosts_and_origins_are_refused_naming_them(headers, reason):
    assert refusal(headers, HOSTS) == reason


def test_the_token_is_compared_whole():
    token = new_token()
    assert len(token) == 43 and new_token() != token
    assert token_refusal(token, token) is None
    assert token_refusal(None, token) == token_refusal("", token) == "no token"
    for wrong in (token[:-1], token + "x", token.upper() if token != token.upper() else token.lower(), "é" * 43):
        assert token_refusal(wrong, token) == "wrong token", wrong


def test_a_token_from_the_environment_is_used_if_long_enough():
    assert token_from({}) is None and token_from({TOKEN_ENV: ""}) is None
    assert token_from({TOKEN_ENV: "k" * MIN_TOKEN_LENGTH}) == "k" * MIN_TOKEN_LENGTH
    with pytest.raises(ValueError, match=f"{TOKEN_ENV} must be at least {MIN_TOKEN_LENGTH} characters"):
        token_from({TOKEN_ENV: "short"})
