"""The jobs behind the console command `tracked-fmus`: the main job (`main`),
the many-seed studies (`study` and the modules it runs), the reference
results (`reference_results`) and the Python-side benchmark (`bench`)."""
