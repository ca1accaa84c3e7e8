// The smallest use of msenv-three: a glossy sphere under an msenv map.
// Serve this folder beside a map written by `msenv bake` (default:
// sunset.volume.ktx2; or ?map=other.ktx2) and open index.html.
import { Mesh, PerspectiveCamera, Scene, SphereGeometry, WebGLRenderer } from 'three';
import { MsenvMapLoader, MsenvMaterial } from '../src/index.js';

const renderer = new WebGLRenderer({ antialias: true });
renderer.setSize(480, 360);
document.body.append(renderer.domElement);
const camera = new PerspectiveCamera(35, 480 / 360, 0.1, 10);
camera.position.set(0, 0.4, 3.2);
camera.lookAt(0, 0, 0);
const scene = new Scene();

const url = new URLSearchParams(location.search).get('map') ?? 'sunset.volume.ktx2';
const map = await new MsenvMapLoader().setFloatLinear(renderer.extensions.has('OES_texture_float_linear')).loadAsync(url);
scene.add(new Mesh(new SphereGeometry(1, 96, 48), new MsenvMaterial({ map, kd: [0.04, 0.04, 0.04], ks: [0.85, 0.85, 0.85], shininess: 300 })));

renderer.setAnimationLoop(() => renderer.render(scene, camera));
(window as unknown as { __msenvReady: boolean }).__msenvReady = true;
