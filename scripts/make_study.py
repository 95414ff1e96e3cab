"""Write the README's synthetic study: 3 runners x 3 speeds x 2 repeats, split-belt CSVs.

    python scripts/make_study.py DIR

Each file s<subject>_v<speed>_r<repeat>.csv (time_s, fz_belt1_N, fz_belt2_N; belt k carries
foot k) holds 24 jog-like stances whose contact time falls 25 ms per m/s (grf_modal.synthetic
.study_trial); analyse them with
grf-modal batch DIR --meta-from-name 's{subject}_v{speed}_r{repeat}' --out OUT.
"""
import sys

from grf_modal.synthetic import write_study

if __name__ == '__main__':
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    print(f'{len(write_study(sys.argv[1]))} recordings in {sys.argv[1]}')
