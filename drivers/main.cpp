// rverepair: command-line entry point (placeholder until the CLI lands).
#include <cstdio>
int main() { std::puts("rverepair " RVE_VERSION); return 0; }
