"""XVAL.md from answered presets (compare/crossval/xval_report.py), with tables of known verdicts in place of runs."""
import math

from compare.cli import main
from compare.crossval import comparison, xval_report
from compare.crossval import decision as dc
from compare.crossval.presets import PRESETS, PresetResult
from compare.crossval.questions import LAMMPS_QUESTIONS, PRESET_QUESTIONS, QUESTIONS, Answer, Asked
from compare.crossval.result import XvalSettings


def row(name, verdict, difference=0.0):
    test = dc.RowTest((dc.Difference(difference, 1.0, 9, True, 10),), 2.0)
    return comparison.Row(name, 20.0, 1.0, 20.0 - difference, 1.0, difference, 1.0, 3.0, verdict == "agree", "deg",
                          "", verdict, 4.0, 2.0, 9.0, True, 10, 0.3, test)


def result(verdicts: dict, questions=PRESET_QUESTIONS) -> PresetResult:
    """A preset whose question tables (of ``questions``) hold a heap-angle row and an f_s(φ) row with the given
    verdicts (question key -> (heap verdict, profile verdict))."""
    answers = {}
    for q in questions:
        heap, profile = verdicts.get(q.key, ("agree", "agree"))
        rows = [row("heap_angle", heap, 3.0 if heap == "disagree" else 0.0), row("f_s(phi)", profile)]
        table = comparison.Comparison("A", "B", rows, "steps 0-10", [], pairing="paired on 10 packings")
        needs = {r.name: 37.2 for r in rows if r.verdict == "inconclusive"}
        answers[q.key] = Answer(q, table, 10, ["yade-hm seed 3: overlap"] if q.key == "law" else [], needs,
                                "the budget of core-minutes is spent" if needs else "every row decided")
    asked = Asked(answers, [], {}, {}, {})
    return PresetResult(PRESETS[3], XvalSettings({}, 40000, list(range(1, 11)), 10000, 240), asked, True, 1.0, 2.0)


def test_the_summary_counts_what_is_decided():
    res = result({"engine": ("agree", "inconclusive"), "leapfrog-dt": ("disagree", "agree")})
    text = "\n".join(xval_report.summary([res]))
    assert "Of 12 rows in 6 tables, 1 (8 %) are inconclusive" in text
    assert "the heap angle is decided in 6 of 6 tables, c(φ) and f_s(φ) in 5 of 6 rows" in text


def test_a_question_lists_its_failed_runs_seeds_to_decide_and_why_it_stopped():
    res = result({"law": ("inconclusive", "agree")})
    text = "\n".join(xval_report.question_section(res.asked.answers["law"]))
    assert "Failed runs (left out with their pair): yade-hm seed 3: overlap." in text
    assert "Seeds stopped at 10: the budget of core-minutes is spent." in text
    assert "| inconclusive | ~38 seeds |" in text


def test_a_leapfrog_time_step_difference_says_yade_needs_half_of_it():
    assert "YADE needs dt/2" in xval_report.time_step_findings([result({"leapfrog-dt": ("disagree", "agree")})])[0]
    assert "is converged for heap_angle, f_s(phi)" in xval_report.time_step_findings([result({})])[0]
    open_ = xval_report.time_step_findings([result({"leapfrog-dt": ("inconclusive", "inconclusive")})])[0]
    assert "No row shows leapfrog" in open_ and "undecided: heap_angle, f_s(phi)" in open_


def test_the_report_and_its_figure_are_written(tmp_path):
    path = xval_report.write_xval_table([result({"law": ("disagree", "disagree")})], tmp_path, "cmd")
    text = path.read_text()
    assert (tmp_path / "figures" / "xval_forest.png").stat().st_size > 0
    assert "## vibrated-bottom" in text and "### law:" in text and "**DISAGREE**" in text
    assert "disagrees in heap_angle by 3 deg" in text
    assert "## Three engines" not in text  # no LAMMPS question asked


def test_the_three_engines_section_reads_the_lammps_questions_beside_the_law(tmp_path):
    """Asked with the LAMMPS questions: their matrix row per preset (reference vs YADE native, reference vs LAMMPS,
    LAMMPS vs YADE native), their full tables in the preset's section, and the default summary unchanged."""
    res = result({"law": ("disagree", "agree"), "lammps-engine": ("agree", "inconclusive"),
                  "lammps-vs-yade-native": ("disagree", "disagree")}, PRESET_QUESTIONS + LAMMPS_QUESTIONS)
    section = xval_report.three_engines([res])
    assert section[0] == "## Three engines"
    assert section[-2] == ("| vibrated-bottom | θ **DISAGREE**; f_s(φ) agree (10 seeds) | θ agree; f_s(φ) "
                           "inconclusive (10 seeds) | θ **DISAGREE**; f_s(φ) **DISAGREE** (10 seeds) |")
    summary = "\n".join(xval_report.summary([res]))
    assert "| lammps-engine | lammps-vs-yade-native |" in summary and "Of 16 rows in 8 tables" in summary
    text = xval_report.write_xval_table([res], tmp_path, "cmd").read_text()
    assert text.index("## Three engines") < text.index("## The time step") < text.index("## The native law") \
        < text.index("### LAMMPS engine:")
    assert "A = reference lee1993+leapfrog, truncated shear history, B = LAMMPS lee1993, truncated shear history" in text
    alone = result({}, LAMMPS_QUESTIONS[:1])
    assert xval_report.three_engines([alone])[-2] == "| vibrated-bottom | not asked | θ agree; f_s(φ) agree (10 seeds) | not asked |"
    assert xval_report.native_distance([alone]) == [] and xval_report.three_engines([result({})]) == []
    assert xval_report.time_step_findings([alone]) == []  # no integrator table: no line of empty words
    alone_text = xval_report.write_xval_table([alone], tmp_path / "alone", "cmd").read_text()
    assert "## The time step" not in alone_text and "## The native law" not in alone_text
    assert xval_report.summary([alone])[0] == "| preset | lammps-engine |"


def test_the_title_and_introduction_name_the_questions_asked():
    """The default six are three questions (the engine, the law, the integrator and its time step); asked with
    LAMMPS's two beside the law, the report says so instead; every question xval-all offers has its words."""
    assert set(xval_report.QUESTION_WORDS) == set(QUESTIONS)
    title, intro = xval_report.asked_words([q.key for q in PRESET_QUESTIONS])
    assert title == "the engine, the law and the integrator" and intro.startswith("Three questions per preset")
    title, intro = xval_report.asked_words(["law", "lammps-engine", "lammps-vs-yade-native"])
    assert title == "the law and the third engine (LAMMPS)" and intro.startswith("Two questions per preset")
    assert "**lammps-engine**" in intro and "**engine**" not in intro and "**integrator**" not in intro
    assert xval_report.asked_words(["gear-dt"])[1].startswith("One question per preset")


def test_xval_all_offers_every_question_by_key_and_asks_the_six_by_default():
    """The parser's repeated keys (it imports no SciPy) are those of compare.crossval.questions."""
    from compare import cli
    assert cli.XVAL_QUESTIONS == tuple(QUESTIONS) and cli.DEFAULT_XVAL_QUESTIONS == tuple(q.key for q in PRESET_QUESTIONS)
    assert cli.build_parser().parse_args(["xval-all", "--out", "x"]).questions == list(cli.DEFAULT_XVAL_QUESTIONS)


def test_needs_text_says_when_there_is_no_estimate():
    a = Answer(PRESET_QUESTIONS[0], None, 4, needs={"heap_angle": math.inf})
    assert xval_report.needs_text(a, "heap_angle") == "no estimate (unreliable error)"


def test_xval_all_refuses_an_unknown_preset_label(tmp_path, capsys):
    assert main(["xval-all", "--out", str(tmp_path / "x"), "--only", "asym-shear"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "not a preset label" in err and "asym-shear, v_s = 10" in err
    assert not (tmp_path / "x").exists()


def test_demo_refuses_a_file_as_its_output(tmp_path, capsys):
    target = tmp_path / "afile"
    target.write_text("mine")
    assert main(["demo", "--out", str(target)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "is a file" in err and target.read_text() == "mine"


def test_the_forest_says_its_interval_and_the_pairs_behind_each_bar(tmp_path, monkeypatch):
    """One bar per table and row (6 questions: heap angle on the left, f_s(φ) on the right), each the 90 %
    t-interval of the TOST (± t(0.95, ν) se_c, in units of the floor) and labelled with its pairs."""
    from matplotlib.container import ErrorbarContainer
    from matplotlib.figure import Figure
    saved = []
    monkeypatch.setattr(Figure, "savefig", lambda self, *args, **kwargs: saved.append(self))
    xval_report.forest([result({"law": ("disagree", "agree")})], tmp_path / "f.png")
    axes = saved[0].axes
    for ax in axes:
        bars = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
        assert len(bars) == len(PRESET_QUESTIONS)
        (segments,) = bars[0].lines[2]
        half = 0.5 * float(abs(segments.get_segments()[0][1, 0] - segments.get_segments()[0][0, 0]))
        assert math.isclose(half, dc.t_quantile(0.95, 9.0) * 1.0 / 2.0)  # se_c 1, dof 9, floor 2
        assert [t.get_text() for t in ax.texts] == ["n=10 pairs"] * len(PRESET_QUESTIONS)
        assert "90% t-interval" in ax.get_xlabel() and "s.e." in ax.get_xlabel()
        assert "(dimensionless)" in ax.get_xlabel()
