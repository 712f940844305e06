"""The read-only paths' benchmark (uwm.build.timings): it reports, it never asserts a time."""
from uwm.build import timings


def test_the_table_gives_min_median_max_per_case():
    text = timings.table({"a": [3.0, 1.0, 2.0]})
    assert text.splitlines()[-1] == "| a | 1.00 | 2.00 | 3.00 |"


def test_the_cases_are_commands_of_this_package():
    assert all(cmd[1] in ("-m", "-c") and ("uwm" in " ".join(cmd)) for cmd in timings.CASES.values())


def test_bad_repeats_is_one_sentence_and_exit_2(capsys):
    assert timings.main(["--repeats", "0"]) == 2
    assert capsys.readouterr().err.strip() == "--repeats must be at least 1"
