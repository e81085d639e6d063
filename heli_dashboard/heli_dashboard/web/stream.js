// The page's WebSocket, in a worker: samples are taken (and stamped with their arrival) as they
// come, whatever the page's render thread is busy with; the page reads them from here.
'use strict';
let url = null;

function connect() {
  const ws = new WebSocket(url);
  ws.onopen = () => postMessage({ k: 'open' });
  ws.onmessage = (ev) => {
    const at = Date.now() / 1000;
    const m = JSON.parse(ev.data);
    m.at = at;
    postMessage(m);
  };
  ws.onclose = () => {
    postMessage({ k: 'close' });
    setTimeout(connect, 2000);
  };
}

onmessage = (ev) => {
  if (url === null) {
    url = ev.data.url;
    connect();
  }
};
