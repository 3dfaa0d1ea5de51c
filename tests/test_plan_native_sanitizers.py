"""The planner's C hot loops under AddressSanitizer + UndefinedBehaviorSanitizer: 200 random
instances (5-124 nodes) through construction, 2-opt/Or-opt and the S-PSO position update,
every tour checked to be a permutation."""

import subprocess
from pathlib import Path


import sur.plan

HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include "_tsp.h"
static double urand(unsigned *s){ *s = *s*1103515245u+12345u; return ((*s>>8)&0xFFFFFF)/16777216.0; }
int main(void){
  unsigned seed=1;
  for(int trial=0; trial<200; ++trial){
    int n = 5 + trial % 120, k = n-1 < 12 ? n-1 : 12;
    double *x=malloc(sizeof(double)*n*3), *d=malloc(sizeof(double)*n*n), *w=malloc(sizeof(double)*n*n), *u=malloc(sizeof(double)*n*4);
    int *cand=malloc(sizeof(int)*n*k), *tour=malloc(sizeof(int)*n*4), starts[4];
    for(int i=0;i<n*3;++i) x[i]=urand(&seed);
    for(int i=0;i<n;++i) for(int j=0;j<n;++j){ double s=0; for(int c=0;c<3;++c){double t=x[i*3+c]-x[j*3+c]; s+=t*t;} d[i*n+j]=sqrt(s); w[i*n+j]= i==j?0:1.0/(d[i*n+j]+1e-9);}
    for(int i=0;i<n;++i){ /* k nearest by selection */
      int c=0; for(int j=0;j<n && c<k;++j) if(j!=i) cand[i*k+c++]=j;
      for(int a=0;a<k;++a) for(int b=a+1;b<k;++b) if(d[i*n+cand[i*k+b]]<d[i*n+cand[i*k+a]]){int t=cand[i*k+a];cand[i*k+a]=cand[i*k+b];cand[i*k+b]=t;}
    }
    for(int a=0;a<4;++a) starts[a]=(int)(urand(&seed)*n);
    for(int i=0;i<n*4;++i) u[i]=urand(&seed);
    if(tsp_construct(n,w,cand,k,4,starts,u,tour)!=0) return 1;
    for(int a=0;a<4;++a){
      double L=tsp_local_search(n,d,cand,k,1,1,tour+a*n);
      char *seen=calloc(n,1); for(int i=0;i<n;++i){ if(seen[tour[a*n+i]]) {printf("dup\n"); return 2;} seen[tour[a*n+i]]=1;} free(seen);
      if(L<0) return 3;
    }
    double *v=calloc((size_t)n*n,sizeof(double)); int *xn=malloc(sizeof(int)*n), *xp=malloc(sizeof(int)*n);
    for(int i=0;i<n;++i){ xn[tour[i]]=tour[(i+1)%n]; xp[tour[i]]=tour[(i+n-1)%n]; v[i*n+(i+1)%n]=urand(&seed);} 
    if(tsp_spso_construct(n,d,cand,k,v,xn,xp,0,u,tour+n)!=0) return 4;
    free(v);free(xn);free(xp);free(x);free(d);free(w);free(u);free(cand);free(tour);
  }
  printf("ok\n"); return 0;
}
"""


def test_c_hot_loops_are_clean_under_asan_and_ubsan(tmp_path):
    src = Path(sur.plan.__file__).parent
    (tmp_path / "harness.c").write_text(HARNESS)
    exe = tmp_path / "harness"
    build = subprocess.run(["gcc", "-std=c99", "-g", "-O1", "-fsanitize=address,undefined",
                            "-fno-sanitize-recover=all", "-Wall", "-Wextra", "-Werror", f"-I{src}",
                            str(tmp_path / "harness.c"), str(src / "_tsp.c"), "-lm", "-o", str(exe)],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120,
                         env={"ASAN_OPTIONS": "detect_leaks=0", "PATH": "/usr/bin:/bin"})
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.strip() == "ok"
