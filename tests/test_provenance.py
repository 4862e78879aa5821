"""Where a result came from (covlm_mj.provenance): commit, packages, machine and processor."""

from __future__ import annotations

from pathlib import Path

from covlm_mj import provenance as prov


def test_provenance_names_the_machine_and_its_processor() -> None:
    record = prov.provenance()
    assert {"commit", "dirty", "command", "packages", "python", "host", "cpus", "cpu", "simd"} <= set(record)
    assert record["packages"]["torch"]


def test_cpu_model_reads_the_name_and_the_widest_simd(tmp_path: Path, monkeypatch) -> None:
    info = tmp_path / "cpuinfo"
    info.write_text(
        "processor\t: 0\nmodel name\t: Test CPU 9000\nflags\t\t: fpu sse4_2 avx avx2 fma\n\n"
        "processor\t: 1\nmodel name\t: Test CPU 9000\nflags\t\t: fpu sse4_2 avx avx2 fma\n"
    )
    real = Path

    def fake(path: str, *args) -> Path:
        return info if path == "/proc/cpuinfo" else real(path, *args)

    monkeypatch.setattr(prov, "Path", fake)
    assert prov.cpu_model() == {"cpu": "Test CPU 9000", "simd": "avx2"}
    info.write_text("model name\t: Old\nflags\t\t: fpu sse4_2\n")
    assert prov.cpu_model() == {"cpu": "Old", "simd": "sse4_2"}


def test_cpu_model_without_proc_cpuinfo(monkeypatch, tmp_path: Path) -> None:
    monkeypatch.setattr(prov, "Path", lambda path, *a: tmp_path / "missing")
    assert set(prov.cpu_model()) == {"cpu", "simd"}
    assert prov.cpu_model()["simd"] is None
