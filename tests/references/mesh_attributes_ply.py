"""Writes mesh_attributes.ply (run in tests/references): an icosphere (two subdivisions of the icosahedron)
with vertex colours (r g b), a one-value vertex attribute (rough_0) and two face attributes (weight_0; tint_r
tint_g tint_b), for tests/mitsuba_refs.rs (see README.md)."""
import math
t=(1+5**0.5)/2
V=[(-1,t,0),(1,t,0),(-1,-t,0),(1,-t,0),(0,-1,t),(0,1,t),(0,-1,-t),(0,1,-t),(t,0,-1),(t,0,1),(-t,0,-1),(-t,0,1)]
F=[(0,11,5),(0,5,1),(0,1,7),(0,7,10),(0,10,11),(1,5,9),(5,11,4),(11,10,2),(10,7,6),(7,1,8),(3,9,4),(3,4,2),(3,2,6),(3,6,8),(3,8,9),(4,9,5),(2,4,11),(6,2,10),(8,6,7),(9,8,1)]
V=[tuple(c/math.sqrt(sum(x*x for x in v)) for c in v) for v in V]
for _ in range(2):
    mid={}
    def m(a,b):
        k=(min(a,b),max(a,b))
        if k not in mid:
            p=[(V[a][i]+V[b][i])/2 for i in range(3)]; l=math.sqrt(sum(x*x for x in p))
            V.append(tuple(x/l for x in p)); mid[k]=len(V)-1
        return mid[k]
    G=[]
    for a,b,c in F:
        ab,bc,ca=m(a,b),m(b,c),m(c,a); G+= [(a,ab,ca),(b,bc,ab),(c,ca,bc),(ab,bc,ca)]
    F=G
out=["ply","format ascii 1.0","comment raylab test mesh, made by tests/references/mesh_attributes_ply.py",
 "element vertex %d"%len(V)]+["property float %s"%n for n in ("x","y","z","r","g","b","rough_0")]+[
 "element face %d"%len(F),"property list uchar int vertex_indices"]+["property float %s"%n for n in ("weight_0","tint_r","tint_g","tint_b")]+["end_header"]
for x,y,z in V:
    out.append("%.6f %.6f %.6f %.4f %.4f %.4f %.4f"%(x,y,z,0.5+0.5*x,0.5+0.5*y,0.5+0.5*z,0.1+0.4*(0.5+0.5*y)))
for i,(a,b,c) in enumerate(F):
    cx=sum(V[k][0] for k in (a,b,c))/3; cz=sum(V[k][2] for k in (a,b,c))/3
    w=1.0 if (i%7)<3 else (0.0 if (i%7)<5 else 0.5)
    out.append("3 %d %d %d %.4f %.4f %.4f %.4f"%(a,b,c,w,0.9 if cx>0 else 0.1,0.6,0.9 if cz>0 else 0.2))
open("mesh_attributes.ply","w").write("\n".join(out)+"\n")
print(len(V),len(F))
