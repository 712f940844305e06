"""The audit memo (`uwm.audit.memo`): read only while its key matches the inputs, else ignored."""
from __future__ import annotations

import pickle

from uwm.audit import evaluation, memo


def _fake(path, data_dir):
    # a payload no rule computes, under the right key: what `claims` returns shows where it came from
    path.write_bytes(pickle.dumps((memo.key(data_dir), [{"id": "ladder-1", "fake": True}])))


def test_a_written_memo_reads_back_as_the_audit(tmp_path, tmp_data):
    out = memo.write(tmp_path / "claims.pickle", tmp_data, evaluation.compute)
    assert memo.read(out, tmp_data) == evaluation.compute(tmp_data)


def test_claims_read_the_memo_only_while_its_key_holds(tmp_path, tmp_data, monkeypatch):
    path = tmp_path / "claims.pickle"
    _fake(path, tmp_data)
    assert "fake" not in evaluation.claims(tmp_data, ids=["ladder-1"])[0]  # no $UWM_AUDIT_MEMO: computed
    monkeypatch.setenv(memo.ENV, str(path))
    assert evaluation.claims(tmp_data, ids=["ladder-1"]) == [{"id": "ladder-1", "fake": True}]
    assert evaluation.claims(tmp_data, ids=["no-such-claim"]) == []
    (tmp_data / "theorem.json").write_text("{}", encoding="utf-8")  # a data file changed: stale
    assert "fake" not in evaluation.claims(tmp_data, ids=["ladder-1"])[0]
    _fake(path, tmp_data)
    monkeypatch.setenv("UWM_PROFILE", "smoke")  # another expected profile: stale
    assert memo.read(path, tmp_data) is None


def test_an_unreadable_memo_is_ignored(tmp_path, tmp_data, monkeypatch):
    path = tmp_path / "claims.pickle"
    path.write_bytes(b"half a file")
    monkeypatch.setenv(memo.ENV, str(path))
    assert memo.read(path, tmp_data) is None
    assert [c["id"] for c in evaluation.claims(tmp_data)] == list(evaluation.ORDERED)
